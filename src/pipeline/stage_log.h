// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Per-stage timing, peak memory and a progress line on stderr.

#include <chrono>
#include <string>
#include <vector>

namespace seistet {

struct StageRecord {
  std::string name;
  double seconds = 0;
  double peak_rss_mb = 0;  ///< process peak resident memory at the end of the stage
  std::string summary;
};

/// Peak resident set size of this process so far (VmHWM), MiB; 0 where unavailable.
double peak_rss_mb();

class StageLog {
 public:
  explicit StageLog(bool quiet = false) : quiet_(quiet), start_(Clock::now()) {}

  /// Starts timing a stage.
  void begin(const std::string& name);
  /// Ends the current stage with a one-line summary, printed with the elapsed times.
  void end(const std::string& summary);

  const std::vector<StageRecord>& records() const { return records_; }
  double elapsed() const;

 private:
  using Clock = std::chrono::steady_clock;
  bool quiet_;
  Clock::time_point start_, stage_start_;
  std::string current_;
  std::vector<StageRecord> records_;
};

}  // namespace seistet
