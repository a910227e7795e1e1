// SPDX-License-Identifier: AGPL-3.0-or-later
#include "pipeline/stage_log.h"

#include <cstdio>
#include <fstream>
#include <sstream>

namespace seistet {

double peak_rss_mb() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmHWM:", 0) == 0) {
      std::istringstream fields(line.substr(6));
      double kb = 0;
      fields >> kb;
      return kb / 1024.0;
    }
  }
  return 0;
}

void StageLog::begin(const std::string& name) {
  current_ = name;
  stage_start_ = Clock::now();
}

void StageLog::end(const std::string& summary) {
  StageRecord r;
  r.name = current_;
  r.seconds = std::chrono::duration<double>(Clock::now() - stage_start_).count();
  r.peak_rss_mb = peak_rss_mb();
  r.summary = summary;
  if (!quiet_) {
    std::fprintf(stderr, "[%8.2f s] %-12s %7.2f s  peak %7.0f MiB  %s\n", elapsed(), r.name.c_str(),
                 r.seconds, r.peak_rss_mb, summary.c_str());
  }
  records_.push_back(std::move(r));
}

double StageLog::elapsed() const {
  return std::chrono::duration<double>(Clock::now() - start_).count();
}

}  // namespace seistet
