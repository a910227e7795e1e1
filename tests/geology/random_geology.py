# SPDX-License-Identifier: AGPL-3.0-or-later
"""Seeded random geology for seistet's property tests and sweeps (numpy only).

    vp, labels, spacing, origin, description = make_model(seed, size="small", **overrides)
    write_model(prefix, model)      # PREFIX.rsf (+ .rsf@) and PREFIX.labels.rsf (+ .rsf@)
    fmax = fmax_for(model, cells)   # --fmax (with --epw 4) for elements spanning `cells` cells

Arrays are shaped (n3, n2, n1) = (y, x, z) in C order, so RSF axis 1 (depth, positive down) is
the fastest; node (i3, i2, i1) sits at (o1 + i1 d1, o2 + i2 d2, o3 + i3 d3) = (z, x, y).

Geology, in the order it happens (each event's detail has its own random stream, so switching
one feature on or off by an override does not change the others):
  deposition of 3-5 layers (velocity gradients inside), some pinching out against each other or
  against the box, lenses 2-8 cells thick in a host layer -> tilting (dip) -> folding ->
  a shear that overturns the fold (recumbent fold: multivalued layer surfaces) -> one or two
  normal faults with throw (possibly crossing) -> a salt-like blob (4550 m/s), possibly reaching
  the top -> erosion: sea water (1500 m/s) above a seafloor, or air (velocity 0, label -1) above
  a topography.
A node's material is found by undoing the deformations (present -> depositional coordinates),
so layer surfaces are level sets of a coordinate map, never height fields.

Velocities come from a ladder of levels at least 19 % apart; a material keeps its level and
rises by at most 3 % over the model's depth, and materials that touch (26-neighbourhood) never
share a level, so every contact is a velocity contrast of at least 15 % (checked at the end).
Labels: the generating material per node, 0..K-1 (water first, then layers top to bottom, then
lenses, then salt; only materials present in the box), air -1.
"""
import math
import os

import numpy as np

LADDER = (1500.0, 1800.0, 2150.0, 2600.0, 3150.0, 3800.0, 4550.0, 5450.0)
WATER_LEVEL, SALT_LEVEL = 0, 6
MAX_GRADIENT = 0.03  # relative velocity rise inside a material over the model's depth
MIN_CONTRAST = 1.15  # v_fast / v_slow at every contact
EPW = 4.0

SIZES = {"small": (20, 40), "medium": (48, 80)}

# Feature switches drawn from the seed; any of them (and the grid) can be overridden.
PARAMETERS = ("n1", "n2", "n3", "d1", "ratio", "layers", "water", "topography", "faults",
              "dip", "fold", "overturned", "pinchouts", "lenses", "salt", "top_body")


def _draw_parameters(rng, size):
    lo, hi = SIZES[size]
    p = {}
    p["n1"], p["n2"], p["n3"] = (int(n) for n in rng.integers(lo, hi + 1, 3))
    p["d1"] = float(rng.choice([10.0, 20.0, 25.0, 40.0]))
    p["ratio"] = int(rng.choice([1, 2, 4], p=[0.5, 0.3, 0.2]))
    p["layers"] = int(rng.integers(3, 6))
    p["water"] = bool(rng.random() < 0.3)
    p["topography"] = bool(not p["water"] and rng.random() < 0.3)
    p["faults"] = int(rng.choice([0, 1, 2], p=[0.35, 0.4, 0.25]))
    p["dip"] = bool(rng.random() < 0.6)
    p["fold"] = bool(rng.random() < 0.6)
    p["overturned"] = bool(rng.random() < 0.2)
    p["pinchouts"] = int(rng.choice([0, 1, 2], p=[0.4, 0.4, 0.2]))
    p["lenses"] = int(rng.choice([0, 1, 2, 3], p=[0.4, 0.3, 0.2, 0.1]))
    p["salt"] = bool(rng.random() < 0.3)
    p["top_body"] = bool(rng.random() < 0.25)
    return p


def _stream(seed, event):
    return np.random.default_rng([seed, event])


def _smooth(rng, x, y, lx, ly, amplitude, modes=3):
    """A smooth random field of (x, y) with wavelengths >= half the box, peak about amplitude."""
    f = np.zeros(np.broadcast(x, y).shape)
    for _ in range(modes):
        kx = 2 * math.pi * rng.uniform(-2.0, 2.0) / lx
        ky = 2 * math.pi * rng.uniform(-2.0, 2.0) / ly
        f += rng.uniform(0.3, 1.0) * np.sin(kx * x + ky * y + rng.uniform(0, 2 * math.pi))
    peak = np.abs(f).max()
    return f * (amplitude / peak) if peak > 0 else f


def _neighbour_pairs(shape):
    """Slices (a, b) of the 13 offsets that, with their opposites, make the 26-neighbourhood."""
    n3, n2, n1 = shape
    for s3 in (0, 1):
        for s2 in (-1, 0, 1):
            for s1 in (-1, 0, 1):
                if (s3, s2, s1) <= (0, 0, 0):
                    continue
                yield ((slice(0, n3 - s3), slice(max(0, -s2), n2 - max(0, s2)),
                        slice(max(0, -s1), n1 - max(0, s1))),
                       (slice(s3, n3), slice(max(0, s2), n2 + min(0, s2)),
                        slice(max(0, s1), n1 + min(0, s1))))


def _contacts(mat):
    """Pairs (a, b), a < b, of materials that are 26-neighbours somewhere (air excluded)."""
    pairs = set()
    for sa, sb in _neighbour_pairs(mat.shape):
        a, b = mat[sa], mat[sb]
        differ = (a != b) & (a >= 0) & (b >= 0)
        if differ.any():
            u = np.stack((np.minimum(a[differ], b[differ]),
                          np.maximum(a[differ], b[differ])), axis=1)
            pairs.update(map(tuple, np.unique(u, axis=0).tolist()))
    return pairs


def min_contrast(vp, labels):
    """The smallest v_fast / v_slow over all 26-neighbour node pairs of different labels."""
    worst = math.inf
    for sa, sb in _neighbour_pairs(labels.shape):
        la, lb, va, vb = labels[sa], labels[sb], vp[sa], vp[sb]
        m = (la != lb) & (la >= 0) & (lb >= 0)
        if m.any():
            r = np.maximum(va[m], vb[m]) / np.minimum(va[m], vb[m])
            worst = min(worst, float(r.min()))
    return worst


def make_model(seed, size="small", **overrides):
    """(vp float32 (n3, n2, n1), labels int32 (n3, n2, n1), (d1, d2, d3), (o1, o2, o3),
    description dict). The same seed and overrides always give the same model."""
    if size not in SIZES:
        raise ValueError(f"size must be one of {sorted(SIZES)}")
    unknown = set(overrides) - set(PARAMETERS)
    if unknown:
        raise ValueError(f"unknown overrides {sorted(unknown)}; known: {PARAMETERS}")
    p = _draw_parameters(np.random.default_rng(seed), size)
    p.update(overrides)
    if p["overturned"]:
        p["fold"] = True
    if p["water"] and p["topography"]:  # one of them: the one asked for wins
        if overrides.get("topography") and not overrides.get("water"):
            p["water"] = False
        else:
            p["topography"] = False

    # Grid.
    g = _stream(seed, 1)
    n1, n2, n3 = p["n1"], p["n2"], p["n3"]
    d1 = p["d1"]
    d = (d1, d1 * p["ratio"], d1 * p["ratio"])
    o = (float(g.choice([0.0, 0.0, -2 * d1, 5 * d1])), float(g.integers(0, 50) * 100.0),
         float(g.integers(0, 50) * 100.0))
    lz, lx, ly = ((n1 - 1) * d[0], (n2 - 1) * d[1], (n3 - 1) * d[2])
    iy, ix, iz = np.meshgrid(np.arange(n3), np.arange(n2), np.arange(n1), indexing="ij")
    z, x, y = iz * d[0], ix * d[1], iy * d[2]  # box-relative; the origin is added on output
    lh = max(lx, ly)
    features, info = [], {}

    # The erosion surface: seafloor or topography (depth below the top of the box).
    e = _stream(seed, 2)
    surface = None
    if p["water"] or p["topography"]:
        mean = lz * (e.uniform(0.1, 0.25) if p["water"] else e.uniform(0.12, 0.3))
        relief = lz * (e.uniform(0.03, 0.08) if p["water"] else e.uniform(0.06, 0.12))
        surface = mean + _smooth(e, x[:, :, :1], y[:, :, :1], lx, ly, relief)
        surface = np.clip(surface, 1.5 * d1, 0.5 * lz)
        features.append("water" if p["water"] else "topography")
        info["surface_depth_m"] = [round(float(surface.min()), 1), round(float(surface.max()), 1)]
    top = surface if surface is not None else np.zeros_like(x[:, :, :1], dtype=float)

    # Present -> depositional coordinates: undo the faults (youngest first), the overturning
    # shear, the fold and the tilt.
    xo, yo, zo = x.astype(float), y.astype(float), z.astype(float)
    f = _stream(seed, 3)
    faults = []
    for k in range(p["faults"]):
        strike = f.uniform(0, 2 * math.pi)
        dip = math.radians(f.uniform(45, 75))
        throw = min(f.uniform(2, 8) * d1, 0.3 * lz)
        hx, hy = math.cos(strike), math.sin(strike)
        xf, yf = f.uniform(0.3, 0.7) * lx, f.uniform(0.3, 0.7) * ly
        zf = f.uniform(0.3, 0.7) * lz
        faults.append((hx, hy, dip, throw, xf, yf, zf))
    hanging = []
    for hx, hy, dip, throw, xf, yf, zf in reversed(faults):
        plane = zf + math.tan(dip) * ((xo - xf) * hx + (yo - yf) * hy)
        hw = zo < plane  # hanging wall: above the plane, which dips toward +h
        hanging.append(hw)
        xo = np.where(hw, xo - throw / math.tan(dip) * hx, xo)
        yo = np.where(hw, yo - throw / math.tan(dip) * hy, yo)
        zo = np.where(hw, zo - throw, zo)
    if faults:
        features.append(f"faults:{len(faults)}")
        info["faults"] = [{"dip_deg": round(math.degrees(fl[2]), 1), "throw_m": round(fl[3], 1),
                           "strike_deg": round(math.degrees(math.atan2(fl[1], fl[0])) % 360, 1)}
                          for fl in faults]
        if len(faults) == 2:
            a, b = hanging
            if all((c1 & c2).any() for c1 in (a, ~a) for c2 in (b, ~b)):
                features.append("crossing")
    fo = _stream(seed, 4)
    if p["fold"]:
        phi = fo.uniform(0, math.pi)
        cx, cy = math.cos(phi), math.sin(phi)
        extent = abs(lx * cx) + abs(ly * cy)
        wavelength = fo.uniform(0.6, 1.2) * extent if p["overturned"] else \
            fo.uniform(0.7, 1.6) * extent
        k = 2 * math.pi / wavelength
        amplitude = lz * (fo.uniform(0.12, 0.2) if p["overturned"] else fo.uniform(0.05, 0.15))
        psi = fo.uniform(0, 2 * math.pi)
        if p["overturned"]:
            # x' = x + s (z - zm) along the fold's wave vector; with A k s > 1 the limbs turn
            # past vertical and each layer surface is multivalued in depth.
            s = fo.uniform(1.6, 3.0) / (amplitude * k)
            zm = 0.5 * lz
            xo = xo - s * (zo - zm) * cx
            yo = yo - s * (zo - zm) * cy
            features.append("overturned")
            info["overturn_Aks"] = round(amplitude * k * s, 2)
        zo = zo - amplitude * np.sin(k * (xo * cx + yo * cy) + psi)
        features.append("fold")
        info["fold"] = {"amplitude_m": round(amplitude, 1), "wavelength_m": round(wavelength, 1)}
    di = _stream(seed, 5)
    if p["dip"]:
        alpha = math.radians(di.uniform(4, 25 if p["ratio"] == 1 else 12))
        beta = di.uniform(0, 2 * math.pi)
        zo = zo - math.tan(alpha) * (xo * math.cos(beta) + yo * math.sin(beta))
        features.append("dip")
        info["dip_deg"] = round(math.degrees(alpha), 1)

    # Layers: boundaries in the depositional depth zo; pinch-outs thin a layer to nothing.
    la = _stream(seed, 6)
    solid = z >= top  # not water or air
    s_solid = zo[solid]
    K = p["layers"]
    while True:
        q = np.sort(la.uniform(0.08, 0.92, K - 1))
        if K == 1 or np.diff(np.r_[0.0, q, 1.0]).min() >= 0.12:
            break
    base = np.quantile(s_solid, q)
    thickness = np.diff(base)  # of the inner layers 1..K-2
    pi = _stream(seed, 7)
    ramp = [np.ones_like(zo) for _ in range(K)]
    pinch_kinds = []
    inner = list(range(1, K - 1))
    for j in range(p["pinchouts"] if inner else 0):
        layer = inner[j % len(inner)] if j < len(inner) else int(pi.choice(inner))
        gamma = pi.uniform(0, 2 * math.pi)
        proj = xo * math.cos(gamma) + yo * math.sin(gamma)
        pmin, pmax = float(proj[solid].min()), float(proj[solid].max())
        kind = "box" if pi.random() < 0.4 else "internal"
        if kind == "box":  # the wedge's tip at the box face (within a cell)
            c = pmin + pi.uniform(-1.0, 1.0) * d[1]
            width = pi.uniform(0.5, 1.0) * (pmax - pmin)
        else:
            c = pmin + pi.uniform(0.3, 0.6) * (pmax - pmin)
            width = pi.uniform(0.2, 0.4) * (pmax - pmin)
        ramp[layer] = ramp[layer] * np.clip((proj - c) / width, 0.0, 1.0)
        pinch_kinds.append(kind)
    # Layer j spans [top_j, bottom_j) with bottom_j = base[j]; a pinching layer's top moves
    # down to its bottom (the layer above fills in).
    layer = np.full(zo.shape, K - 1, dtype=np.int32)
    for j in range(K - 2, -1, -1):
        if j >= 1:
            top_j = base[j] - thickness[j - 1] * ramp[j]
        else:
            top_j = -np.inf
        layer = np.where((zo < base[j]) & (zo >= top_j), j, layer)
    # Above a pinched layer's shrunken top lies the layer above it: nodes between base[j-1]
    # and top_j belong to j-1.
    for j in range(1, K - 1):
        top_j = base[j] - thickness[j - 1] * ramp[j]
        layer = np.where((zo >= base[j - 1]) & (zo < top_j), j - 1, layer)
    mat = layer.copy()
    features.insert(0, f"layers:{K}")
    if pinch_kinds:
        features.append("pinch:" + ",".join(pinch_kinds))

    # Lenses, in depositional coordinates (folded and faulted with their host).
    le = _stream(seed, 8)
    lens_ids, lens_info = [], []
    top_row = np.argmax(solid, axis=2)  # first solid node of every column
    for i in range(p["lenses"]):
        code = K + i
        if p["top_body"] and not p["salt"] and i == 0:
            col3, col2 = int(le.integers(n3)), int(le.integers(n2))
            c = (col3, col2, int(top_row[col3, col2]))
        else:
            host = int(le.integers(K))
            nodes = np.argwhere((mat == host) & solid)
            if len(nodes) == 0:
                continue
            c = tuple(nodes[le.integers(len(nodes))])
        xc, yc, sc = xo[c], yo[c], zo[c]
        cells = int(le.integers(2, 9))
        t = cells * d1
        ra = min(le.uniform(4, 10) * d[1], 0.4 * lh)
        rb = ra * le.uniform(0.5, 1.0)
        th = le.uniform(0, math.pi)
        u = ((xo - xc) * math.cos(th) + (yo - yc) * math.sin(th)) / ra
        v = (-(xo - xc) * math.sin(th) + (yo - yc) * math.cos(th)) / rb
        r2 = u * u + v * v
        inside = (r2 < 1) & (np.abs(zo - sc) < 0.5 * t * (1 - r2)) & solid
        if inside.sum() < 4:
            continue
        mat = np.where(inside, code, mat)
        lens_ids.append(code)
        lens_info.append({"thickness_cells": cells, "radius_m": round(ra, 1)})
    if lens_ids:
        features.append(f"lenses:{len(lens_ids)}")

    # Salt: a perturbed ellipsoid, sometimes with a stem to the bottom (a diapir).
    sa = _stream(seed, 9)
    salt_code = K + p["lenses"]
    if p["salt"]:
        rx, ry = sa.uniform(0.15, 0.3) * lx, sa.uniform(0.15, 0.3) * ly
        rz = sa.uniform(0.15, 0.3) * lz
        xc, yc = sa.uniform(0.3, 0.7) * lx, sa.uniform(0.3, 0.7) * ly
        if p["top_body"]:
            ci = (min(int(round(yc / d[2])), n3 - 1), min(int(round(xc / d[1])), n2 - 1))
            zc = float(top[ci][0]) + 0.4 * rz
        else:
            zc = sa.uniform(0.35, 0.7) * lz
        rho = np.sqrt(((x - xc) / rx) ** 2 + ((y - yc) / ry) ** 2 + ((z - zc) / rz) ** 2)
        w = [sa.uniform(-3, 3) / r for r in (rx, ry, rz)]
        wobble = 1 + 0.15 * np.sin(w[0] * x + w[1] * y + w[2] * z + sa.uniform(0, 6.3))
        salt = rho < wobble
        if sa.random() < 0.5:
            stem = np.sqrt(((x - xc) / (0.45 * rx)) ** 2 + ((y - yc) / (0.45 * ry)) ** 2) < 1
            salt |= stem & (z > zc)
            features.append("salt:diapir")
        else:
            features.append("salt")
        salt &= solid
        mat = np.where(salt, salt_code, mat)
    if p["top_body"] and (p["salt"] or lens_ids):
        features.append("top-body")
    water_code = salt_code + 1
    if p["water"]:
        mat = np.where(solid, mat, water_code)
    elif p["topography"]:
        mat = np.where(solid, mat, -1)

    # Compact labels: water, layers top to bottom, lenses, salt; only those present.
    present = set(np.unique(mat).tolist())
    order = [water_code] + list(range(K)) + lens_ids + [salt_code]
    codes = [c for c in order if c in present]
    label_of = {c: i for i, c in enumerate(codes)}
    lut = np.full(water_code + 2, -1, dtype=np.int32)
    for c, i in label_of.items():
        lut[c] = i
    labels = lut[mat]  # air (-1) indexes the last entry, which stays -1

    # Velocity levels: water 0, salt 6, layers distinct (increasing with depth, sometimes one
    # inversion), lenses a level no neighbour has.
    ve = _stream(seed, 10)
    level = {water_code: WATER_LEVEL, salt_code: SALT_LEVEL}
    free = [1, 2, 3, 4, 5, 7] if p["salt"] else [1, 2, 3, 4, 5, 6, 7]
    chosen = sorted(ve.choice(free, size=K, replace=False).tolist())
    if K >= 2 and ve.random() < 0.2:
        j = int(ve.integers(K - 1))
        chosen[j], chosen[j + 1] = chosen[j + 1], chosen[j]
        features.append("inversion")
    for j in range(K):
        level[j] = chosen[j]
    contacts = _contacts(np.where(mat >= 0, mat, -1))
    dropped = 0
    for code in lens_ids:
        if code not in present:
            continue
        neighbours = {b if a == code else a for a, b in contacts if code in (a, b)}
        taken = {level[c] for c in neighbours if c in level}
        options = [lv for lv in free if lv not in taken]
        if not options:  # no level left: the lens becomes part of its surroundings
            host = max(neighbours, key=lambda c: int((mat == c).sum()))
            mat = np.where(mat == code, host, mat)
            labels = np.where(labels == label_of[code], label_of[host], labels)
            dropped += 1
            continue
        level[code] = int(ve.choice(options))
    gradient = {c: (0.0 if c in (water_code, salt_code) else ve.uniform(0, MAX_GRADIENT))
                for c in level}
    vp = np.zeros(mat.shape, dtype=np.float64)
    for c in set(np.unique(mat).tolist()) - {-1}:
        m = mat == c
        vp[m] = LADDER[level[c]] * (1 + gradient[c] * z[m] / lz)
    vp = vp.astype(np.float32)
    if dropped:  # relabel compactly again
        keep = np.unique(labels[labels >= 0])
        remap = np.full(int(labels.max()) + 2, -1, dtype=np.int32)
        remap[keep] = np.arange(len(keep), dtype=np.int32)
        labels = remap[labels]
    contrast = min_contrast(vp, labels)
    if contrast < MIN_CONTRAST:
        raise RuntimeError(f"seed {seed}: a contact has only {contrast:.3f} velocity contrast")

    if p["ratio"] != 1:
        features.append(f"aniso:{p['ratio']}")
    nlabels = int(labels.max()) + 1
    velocities = [float(vp[labels == i].min()) for i in range(nlabels)]
    description = {
        "seed": int(seed), "size": size, "grid": [n1, n2, n3], "spacing": list(d),
        "origin": list(o), "features": features, "parameters": p, "labels": nlabels,
        "label_velocity_min": [round(v, 1) for v in velocities],
        "air_nodes": int((labels < 0).sum()), "min_contrast": round(contrast, 4),
        "lenses": lens_info, **info}
    return vp, labels.astype(np.int32), d, o, description


def sharp_contrast_model():
    """Salt at 4.5 km/s in a folded sediment graded from 4.0 km/s by 0.25 % per node, on a grid
    with a non-zero origin: the salt's 5-12 % contrast is below the default --jump (10 %) at
    its base, yet it must keep its own region (the sharp-step rule). Same tuple as make_model;
    seed is -1."""
    n1, n2, n3 = 36, 30, 28
    d, o = (20.0, 25.0, 25.0), (150.0, -4000.0, 12500.0)
    z = np.arange(n1)[None, None, :] * d[0]
    x = np.arange(n2)[None, :, None] * d[1]
    y = np.arange(n3)[:, None, None] * d[2]
    fold = 60.0 * np.sin(2 * np.pi * x / (n2 * d[1])) * np.cos(np.pi * y / (n3 * d[2]))
    node = np.clip((z + fold) / d[0], 0, None)
    vp = (4000.0 * 1.0025 ** node).astype(np.float32)
    cx, cy = 0.5 * (n2 - 1) * d[1], 0.45 * (n3 - 1) * d[2]
    salt = ((x - cx) / 200.0) ** 2 + ((y - cy) / 180.0) ** 2 + ((z - 420.0) / 170.0) ** 2 < 1
    salt = np.broadcast_to(salt, vp.shape)
    vp[salt] = 4500.0
    labels = salt.astype(np.int32)
    description = {"seed": -1, "size": "small", "grid": [n1, n2, n3], "spacing": list(d),
                   "origin": list(o), "features": ["salt", "sharp-small-contrast", "origin"],
                   "labels": 2, "air_nodes": 0,
                   "min_contrast": round(min_contrast(vp, labels), 4)}
    return vp, labels, d, o, description


def feature_string(model):
    return " ".join(model[4]["features"])


def write_rsf(prefix, array, d, o, comment="seistet random geology"):
    """PREFIX.rsf (header) and PREFIX.rsf@ (little-endian float32, axis 1 fastest) for an array
    shaped (n3, n2, n1). PREFIX may end in .rsf. Returns the header path."""
    if prefix.endswith(".rsf"):
        prefix = prefix[:-4]
    header, data = prefix + ".rsf", prefix + ".rsf@"
    n3, n2, n1 = array.shape
    np.ascontiguousarray(array, dtype="<f4").tofile(data)
    with open(header, "w") as out:
        out.write(f"{comment}\n"
                  f"\tn1={n1} d1={d[0]!r} o1={o[0]!r} label1=\"Depth\" unit1=\"m\"\n"
                  f"\tn2={n2} d2={d[1]!r} o2={o[1]!r} label2=\"X\" unit2=\"m\"\n"
                  f"\tn3={n3} d3={d[2]!r} o3={o[2]!r} label3=\"Y\" unit3=\"m\"\n"
                  # relative to the header's directory, as seistet resolves it
                  f"\tesize=4 data_format=\"native_float\" in=\"{os.path.basename(data)}\"\n")
    return header


def write_model(prefix, model):
    """PREFIX.rsf (velocity) and PREFIX.labels.rsf (labels as floats); returns the model path."""
    vp, labels, d, o, desc = model
    path = write_rsf(prefix, vp, d, o, f"seistet random geology seed {desc['seed']}: "
                     + " ".join(desc["features"]))
    write_rsf(prefix + ".labels", labels.astype(np.float32), d, o, "material labels, air -1")
    return path


def read_rsf(header):
    """(array (n3, n2, n1) float32, d, o) of a header written by write_rsf (or similar)."""
    fields = {}
    with open(header, "rb") as f:
        text = f.read().split(b"\014\014\004")[0].decode(errors="replace")
    for word in text.replace('"', "").split():
        if "=" in word:
            k, _, v = word.partition("=")
            fields[k] = v
    n = [int(fields.get(f"n{a}", 1)) for a in (1, 2, 3)]
    d = tuple(float(fields.get(f"d{a}", 1)) for a in (1, 2, 3))
    o = tuple(float(fields.get(f"o{a}", 0)) for a in (1, 2, 3))
    data = os.path.join(os.path.dirname(header), fields["in"])
    dtype = ">f4" if fields.get("data_format") == "xdr_float" else "<f4"
    a = np.fromfile(data, dtype=dtype, count=n[0] * n[1] * n[2]).reshape(n[2], n[1], n[0])
    return a.astype(np.float32), d, o


def fmax_for(model, cells, epw=EPW):
    """--fmax that makes the target edge h = v / (fmax epw) span `cells` of the smallest
    spacing at the model's median (non-air) velocity."""
    vp, _, d, _, _ = model
    v = float(np.median(vp[vp > 0]))
    return v / (cells * min(d) * epw)


if __name__ == "__main__":
    import json
    import sys
    for s in (sys.argv[1:] or ["1"]):
        model = make_model(int(s))
        print(json.dumps(model[4]))
