"""The damaged cabin of Cao et al. section 3 (Table 1, Figs 10-22): a U-shaped hull section with a broadside
opening floods and heels, with and without air, with deck openings of several sizes.

Each run writes bodies.csv (heel, barycentre), flooding.csv (water and air in the hold, the velocity at each
opening, trapped air pockets) and snapshots; ``validate`` tabulates per run the figures of the paper's
findings, checks the findings (a)-(f) one by one where their cases have run, and draws charts like Figs 10-22.
The geometry, the scheme and every choice the paper leaves open are in the scenes ``cabin`` and ``cabin-single``
(sphkit/scenes/) and docs/methods.md ("The damaged cabin").
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np

from ..runner import SAME_RUNS, measured_rate, needs_run, summary_short_of, time_note

B_OPEN = 4.0  #: b, the broadside opening's height [m]
BREADTH = 16.0  #: B [m]
CENTRE_X = 35.0  #: the hull's centre line [m]
SNAPSHOT_TIMES = (4.0, 5.0, 6.0, 10.0)  #: Fig. 10
#: the window of the deck openings' early peak [s]: Cao et al. (section 3.3, Fig. 15) see the air leave the deck
#: opening fastest as the flooding water closes the broadside opening, at t = 5.1 s
EARLY_PEAK_T = 6.0

#: case -> (scene, deck openings [(centre from the centre line, width)] or None for an intact hull, what it is)
CASES = {
    "1": ("cabin-single", [], "no air"),
    "2": ("cabin", [], "air, no deck opening"),
    "3": ("cabin", [(0.0, B_OPEN / 2)], "deck opening b/2"),
    "4": ("cabin", [(0.0, B_OPEN / 4)], "deck opening b/4"),
    "5": ("cabin", [(0.0, B_OPEN / 8)], "deck opening b/8"),
    "6": ("cabin", [(0.0, B_OPEN / 10)], "deck opening b/10"),
    "7": ("cabin", [(-BREADTH / 3, B_OPEN / 12), (0.0, B_OPEN / 12), (BREADTH / 3, B_OPEN / 12)],
          "three deck openings of b/12, B/3 apart"),
    "intact": ("cabin-single", None, "intact hull, no air"),
    "intact-air": ("cabin", None, "intact hull, with air"),
}
#: the deck opening's width of the single-opening cases (Figs 16-19)
OPENING_SIZE = {"3": B_OPEN / 2, "4": B_OPEN / 4, "5": B_OPEN / 8, "6": B_OPEN / 10}

_PAPER_WATER = {"name": "tait", "rho0": 1000.0, "gamma": 7.0, "sound_speed": 62.64}
_PAPER_SCHEME = {"scheme.formulation": "volume",
                 "scheme.viscosity": {"name": "monaghan-artificial", "alpha": 0.03, "walls": "free-slip"},
                 "scheme.boundary": {"name": "dummy-adami", "layers": 3},
                 "scheme.filter": {"name": "shepard", "every": 20}, "cfl": 0.1}
#: variant -> {scene name -> overrides}. ``riemann``: the scenes as they are (the two-phase Riemann-SPH with physical
#: air); ``paper``: Cao et al.'s scheme (Tait with one B, c_a = 12.5 c_w, cohesion chi = 0.5, P0 = 1000 Pa, the
#: volume formulation, Monaghan's viscosity alpha = 0.03, Adami's dummy particles, Shepard every 20 steps)
VARIANTS = {
    "riemann": {"cabin": {}, "cabin-single": {}},
    "paper": {
        "cabin": {**_PAPER_SCHEME, "phases.water.eos": {**_PAPER_WATER, "background_pressure": 1000.0},
                  "phases.air.stiffness_from": "water",
                  "phases.air.eos": {"name": "tait", "rho0": 1.29, "gamma": 1.4, "chi": 0.5,
                                     "background_pressure": 1000.0},
                  "checks.density_bounds": [0.5, 2.0]},
        "cabin-single": {**_PAPER_SCHEME, "phases.water.eos": _PAPER_WATER},
    },
}
#: variant -> the rate its cabin runs held on the 2-core dev machine, alone, 2 threads [particle-steps/s] and
#: where: what a cost line uses until runs in the output folder measure their own (docs/performance.md)
NOMINAL_RATES = {"riemann": (0.6e6, "the Riemann cabin's runs on the 2-core dev machine (0.5-1.0 M)"),
                 "paper": (0.65e6, "the paper's scheme's cabin runs on the 2-core dev machine (0.4-0.8 M)")}
#: variant -> the scenes' terms it leaves out (the paper's scheme has no transport correction; it keeps the
#: scenes' contact of the hull with the walls)
DROPPED_TERMS = {"paper": ("transport-correction",)}


#: the scenes' own domain width and air layer's top [m]: a run with these values has no tag in its folder's name
DEFAULT_WIDTH, DEFAULT_AIR_TOP = 70.0, 8.0


def run_dir(out, variant, dx, case, width=None, air_top=None) -> Path:
    width = None if width == DEFAULT_WIDTH else width
    air_top = None if air_top == DEFAULT_AIR_TOP else air_top
    tag = (f"-w{width:g}" if width else "") + (f"-air{air_top:g}" if air_top else "")
    return Path(out) / variant / f"dx{dx:g}" / f"case{case}{tag}"


def _rate_dirs(out, variant, dx, case, records=None):
    """:func:`time_note`'s arguments for one run: the runs whose rate stands for its, the variant's nominal rate, and
    which runs they are. They are the same variant, dx and scene (one phase or two), each the run's folder in ``out``
    where it has a summary, else its record in ``records`` (:func:`record_path`) if any; where none of them has a
    rate, those of the same variant and scene at the other dx there are (the rate per particle-step changes little
    with dx, docs/performance.md)."""
    def at(level):
        got = []
        for c in CASES:
            if CASES[c][0] != CASES[case][0]:
                continue
            d = run_dir(out, variant, level, c)
            rec = record_path(records, variant, level, c) if records is not None else None
            got.append(rec if rec is not None and not (d / "summary.json").exists() and rec.exists() else d)
        return got

    nominal, same = NOMINAL_RATES.get(variant), at(dx)
    if measured_rate(same) is not None:
        return same, nominal, SAME_RUNS
    found = {_number(p.name[2:]) for p in (Path(out) / variant).glob("dx*")}
    if records is not None:
        found |= {record_dx(p, variant) for p in Path(records).glob(f"{variant}_dx*_case*.json")}
    levels = [lv for lv in sorted(found - {None, float(dx)}) if measured_rate(at(lv)) is not None]
    if not levels:
        return same, nominal, SAME_RUNS
    return ([d for lv in levels for d in at(lv)], nominal,
            f"of this variant and scene at dx = {', '.join(f'{lv:g}' for lv in levels)} m here or in its records "
            f"(none at this dx)")


def _number(text):
    try:
        return float(text)
    except ValueError:
        return None


def scene_for(case, variant, dx, end, out, width=None, air_top=None, overrides=None):
    """The scene of one run. ``width``: the domain's width [m], the hull kept at its centre; ``air_top``: the top
    of the air layer above the sea [m] (the scene's: 8 m)."""
    from ..scene import load_scene

    if case not in CASES:
        raise ValueError(f"case {case!r}: allowed {', '.join(CASES)}")
    if variant not in VARIANTS:
        raise ValueError(f"variant {variant!r}: allowed {', '.join(VARIANTS)}")
    name, deck, _ = CASES[case]
    over = {"dx": dx, "end_time": end, "output.dir": str(out), "output.checkpoint_minutes": 10.0,
            **VARIANTS[variant][name]}
    if deck is None:
        over["bodies.0.side_opening"] = "none"
    else:
        over["bodies.0.deck_openings"] = [{"center": c, "width": w} for c, w in deck]
    scene = load_scene(name, over)
    if DROPPED_TERMS.get(variant):
        data = scene.model_dump()
        data["scheme"]["terms"] = [t for t in data["scheme"]["terms"] if t["name"] not in DROPPED_TERMS[variant]]
        scene = type(scene).model_validate(data)
    if width or air_top:
        data = scene.model_dump()
        lo, hi = list(data["domain"]["min"]), list(data["domain"]["max"])
        if width:
            lo[0], hi[0] = CENTRE_X - width / 2, CENTRE_X + width / 2
        top_air = air_top or max((b["max"][1] for b in data["blocks"] if b.get("max")), default=hi[1])
        if air_top:
            hi[1] = max(hi[1], air_top + 12.0)  # the side walls stand 12 m above the air
        data["domain"] = {"min": lo, "max": hi}
        for b in data["blocks"]:
            if b.get("min") is not None:
                b["min"] = [lo[0], b["min"][1]]
                b["max"] = [hi[0], top_air if b["min"][1] >= 0.0 else b["max"][1]]
        scene = type(scene).model_validate({**overrides_applied(data, overrides)})
    elif overrides:
        scene = type(scene).model_validate(overrides_applied(scene.model_dump(), overrides))
    return scene


def overrides_applied(data, overrides):
    from ..scene import apply_override

    for k, v in (overrides or {}).items():
        apply_override(data, k, v)
    return data


def estimate(case, variant, dx, end, width=None, air_top=None, overrides=None):
    import tempfile

    return scene_for(case, variant, dx, end, tempfile.gettempdir(), width, air_top, overrides).cost()


# --------------------------------------------------------------------------- reading a run
def _csv(path: Path) -> dict:
    head = path.read_text().splitlines()[0].split(",")
    d = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {c: d[:, k] for k, c in enumerate(head)}


def load(d: Path) -> dict:
    """bodies.csv and flooding.csv of a run, on their own time axes: {"body": {...}, "flood": {...}}."""
    out = {"body": _csv(d / "bodies.csv")}
    if (d / "flooding.csv").exists():
        out["flood"] = _csv(d / "flooding.csv")
    return out


def heel_deg(body):
    """Heel [deg], positive towards the opening's side (the left: theta > 0 lowers it)."""
    return np.degrees(body["theta"])


def first_max_heel(t, heel, drop=0.5):
    """(time, value) of the first maximum of the heel: its running maximum once the heel has fallen ``drop``
    degrees below it; (nan, nan) when it never falls back."""
    run = np.maximum.accumulate(heel)
    back = np.flatnonzero((run - heel > drop) & (run > 1.0))
    if not len(back):
        return float("nan"), float("nan")
    k = int(np.argmax(heel[: back[0] + 1]))
    return float(t[k]), float(heel[k])


def _at(t, y, when):
    return float(np.interp(when, t, y)) if len(t) and t[-1] >= when - 0.05 else float("nan")  # a sample apart


def _early_peak(t, v):
    """The largest of ``v`` (nan where no air is there) up to :data:`EARLY_PEAK_T`."""
    v = np.nan_to_num(np.asarray(v, dtype=float)[np.asarray(t) <= EARLY_PEAK_T], nan=0.0)
    return float(v.max()) if len(v) else float("nan")


def metrics(d: Path, case: str) -> dict:
    r = load(d)
    b = r["body"]
    t, heel = b["time"], heel_deg(b)
    row = {"t_end": float(t[-1])}
    row["t_heel_max1"], row["heel_max1"] = first_max_heel(t, heel)
    after = t > row["t_heel_max1"] if np.isfinite(row["t_heel_max1"]) else np.zeros(len(t), bool)
    row["heel_min_after"] = float(heel[after].min()) if after.any() else float("nan")
    for when in (4.0, 6.0, 10.0, 15.0):
        row[f"heel_t{when:g}"] = _at(t, heel, when)
        row[f"dxG_t{when:g}"] = _at(t, b["x"] - b["x"][0], when)
        row[f"dzG_t{when:g}"] = _at(t, b["z"] - b["z"][0], when)
    row["vxG_min"], row["vzG_min"] = float(b["vx"].min()), float(b["vz"].min())
    if case.startswith("intact"):  # the draught's change is minus the heave of G
        row["draught_err_mean"] = float(-np.mean(b["z"] - b["z"][0]) / 4.2)
        row["heave_max_over_d"] = float(np.abs(b["z"] - b["z"][0]).max() / 4.2)
        row["heel_abs_max"] = float(np.abs(heel).max())
    f = r.get("flood")
    if f is not None:
        tf = f["t"]
        for when in (2.0, 4.0, 6.0, 10.0, 15.0):
            row[f"flood_t{when:g}"] = _at(tf, f["area_water"], when)
        for col in f:
            if col.startswith("v_") and "_deck" in col:
                v = np.nan_to_num(f[col], nan=0.0)
                row[f"peak_{col}"] = float(v.max())
                row[f"t_peak_{col}"] = float(tf[int(np.argmax(v))])
                row[f"peak_early_{col}"] = _early_peak(tf, f[col])
        if "pocket_area" in f:  # a pocket of >= 1 m^2 that lasts 1 s (a bubble cut off for an instant is not one)
            big = f["pocket_area"] >= 1.0
            row["t_pocket"] = float("nan")
            for k in np.flatnonzero(big):
                last = tf <= tf[k] + 1.0
                if tf[k] + 1.0 <= tf[-1] and big[k:][last[k:]].all():
                    row["t_pocket"] = float(tf[k])
                    break
            row["pocket_area_end"] = float(f["pocket_area"][-1])
    return row


# --------------------------------------------------------------------------- records of runs
#: a run's record: its table row (computed from the full series), its summary and its series thinned to one sample
#: every RECORD_EVERY s, enough for the table, the findings and the curve charts where the run's folder is gone
RECORD_FORMAT = "sphkit-cabin-record/1"
RECORD_EVERY = 0.04  #: [s]
#: the summary's fields a record keeps
_RECORD_SUMMARY = ("ok", "error", "end_time", "time", "particles", "steps", "dt", "wall_s", "wall_s_total",
                   "particle_steps_per_s", "particle_steps_per_s_total", "threads")


def record_path(folder, variant, dx, case) -> Path:
    return Path(folder) / f"{variant}_dx{dx:g}_case{case}.json"


def record_dx(path, variant):
    """The dx in the name :func:`record_path` gave a record of ``variant``, or None where it is not a number."""
    return _number(Path(path).name[len(variant) + 3:].rsplit("_case", 1)[0])


def _thin(t, every):
    """Indices of the first sample in each interval of ``every`` seconds, and the last sample."""
    k = np.flatnonzero(np.diff(np.floor(np.asarray(t) / every + 1e-9), prepend=-np.inf) > 0)
    return np.unique(np.append(k, len(t) - 1)) if len(t) else k


def write_record(path, key: dict, row: dict, data: dict, summary: dict, every=RECORD_EVERY):
    """Write one run's record (JSON): ``key`` (variant, dx, case), ``row``, ``summary`` (its fields in
    ``_RECORD_SUMMARY``) and the series of ``data`` ({"body": ..., "flood": ...}) every ``every`` s."""
    from ..output import atomic_write_text

    series = {}
    for name, tcol in (("body", "time"), ("flood", "t")):
        if name in data:
            keep = _thin(data[name][tcol], every)
            series[name] = {c: [float(f"{v:.7g}") for v in np.asarray(a, dtype=float)[keep]]
                            for c, a in data[name].items()}
    rec = {"format": RECORD_FORMAT, "key": key, "every_s": every, "row": row,
           "summary": {k: summary[k] for k in _RECORD_SUMMARY if k in summary}, **series}
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    # one line per key, and per column of a series (a record is read by machines, diffed by people)
    parts = []
    for k, v in rec.items():
        if k in series:
            cols = ",\n".join(f"  {json.dumps(c)}: {json.dumps(a)}" for c, a in v.items())
            parts.append(f"{json.dumps(k)}: {{\n{cols}\n }}")
        else:
            parts.append(f"{json.dumps(k)}: {json.dumps(v, default=float)}")
    atomic_write_text(path, "{\n" + ",\n".join(parts) + "\n}\n")


def _standing_record(records, variant, dx, case, end):
    """(row, series) of the record in ``records`` that stands in for a missing run: one that reached ``end`` or
    was stopped by a health check; None where there is none."""
    rec = record_path(records, variant, dx, case) if records is not None else None
    if rec is None or not rec.exists():
        return None
    row, series, summary = read_record(rec)
    return None if summary_short_of(summary, end) else (row, series)


def read_record(path):
    """(row, data, summary) of a record written by :func:`write_record`; the series as numpy arrays."""
    rec = json.loads(Path(path).read_text())
    if rec.get("format") != RECORD_FORMAT:
        raise ValueError(f"{path}: format {rec.get('format')!r}, expected {RECORD_FORMAT!r} (a record written by "
                         f"'sphkit validate cabin --records DIR')")
    data = {name: {c: np.asarray(v, dtype=float) for c, v in rec[name].items()} for name in ("body", "flood")
            if name in rec}
    return rec["row"], data, rec["summary"]


# --------------------------------------------------------------------------- the paper's findings
def findings(rows: dict) -> list[dict]:
    """The findings (a)-(f) of Cao et al. section 3 checked on ``rows`` ({case: (metrics, run data)}) where their
    cases have run; each {"id", "finding", "measured", "holds"}."""
    out = []

    def have(*cs):
        return all(c in rows for c in cs)

    def early(c, col):  # the early peak: a row's own, else from its series (a record's, every RECORD_EVERY s)
        row = rows[c][0]
        return row[f"peak_early_{col}"] if f"peak_early_{col}" in row else _early_peak(rows[c][1]["flood"]["t"],
                                                                                        rows[c][1]["flood"][col])

    if have("1", "2"):
        f1, f2 = rows["1"][1].get("flood"), rows["2"][1].get("flood")
        ts = np.arange(2.0, 8.01, 0.5)
        ts = ts[(ts <= f1["t"][-1]) & (ts <= f2["t"][-1])]
        ratio = np.interp(ts, f2["t"], f2["area_water"]) / np.maximum(np.interp(ts, f1["t"], f1["area_water"]), 1e-9)
        m = float(np.mean(ratio)) if len(ratio) else float("nan")
        judged = len(ratio) and ts[-1] >= 6.0  # judged on runs that share t = 2-6 s at least
        out.append({"id": "a", "finding": "with air the flooded water is about half of that without (Fig. 13)",
                    "measured": (f"flood(case 2) / flood(case 1) over t = 2-{ts[-1]:g} s: mean {m:.2f} (range "
                                 f"{ratio.min():.2f}-{ratio.max():.2f})" if len(ratio) else "no common time after 2 s")
                                + ("" if judged else f"; the runs share t <= {min(f1['t'][-1], f2['t'][-1]):.2f} s "
                                                     f"only (not judged: 6 s at least)"),
                    "holds": bool(0.35 <= m <= 0.65) if judged else None})
        b1, b2 = rows["1"][1]["body"], rows["2"][1]["body"]
        t1 = rows["1"][0]["t_heel_max1"]
        t_short = min(b1["time"][-1], b2["time"][-1])
        if np.isfinite(t1) and t_short <= t1:
            out.append({"id": "b", "finding": "air changes neither heel nor barycentre before the first maximum heel, "
                                              "and reduces the heel after it (Figs 11-12)",
                        "measured": f"a run ended at t = {t_short:.2f} s, before the first maximum heel without air "
                                    f"({t1:.2f} s): not judged", "holds": None})
        elif np.isfinite(t1):
            tt = np.linspace(0.0, t1, 50)
            dh = np.abs(np.interp(tt, b2["time"], heel_deg(b2)) - np.interp(tt, b1["time"], heel_deg(b1))).max()
            dz = np.abs(np.interp(tt, b2["time"], b2["z"]) - np.interp(tt, b1["time"], b1["z"])).max()
            h1, h2 = rows["1"][0]["heel_max1"], rows["2"][0]["heel_max1"]
            lo1, lo2 = rows["1"][0]["heel_min_after"], rows["2"][0]["heel_min_after"]
            t_end = min(b1["time"][-1], b2["time"][-1])
            ta = np.linspace(t1, t_end, 200)
            a1 = np.abs(np.interp(ta, b1["time"], heel_deg(b1))).max()
            a2 = np.abs(np.interp(ta, b2["time"], heel_deg(b2))).max()
            out.append({"id": "b", "finding": "air changes neither heel nor barycentre before the first maximum heel, "
                                              "and reduces the heel after it (Figs 11-12)",
                        "measured": f"before t = {t1:.2f} s: max |heel difference| {dh:.2f} deg, max |z_G difference| "
                                    f"{dz:.3f} m; first maximum {h1:.1f} (no air) vs {h2:.1f} deg (air); after it, the "
                                    f"heel to the other side {lo1:.1f} vs {lo2:.1f} deg and the largest |heel| to "
                                    f"t = {t_end:.1f} s {a1:.1f} vs {a2:.1f} deg",
                        "holds": bool(dh < 0.25 * abs(h1) and a2 < a1)})
    sizes = [c for c in ("3", "4", "5", "6") if c in rows]
    if len(sizes) >= 3:
        pk = {c: rows[c][0].get("peak_v_air_deck0", float("nan")) for c in sizes}
        # the width the particles have (width / dx columns, rounded half up), else the nominal one
        width = {c: (rows[c][0].get("openings_resolved_m") or {}).get("deck0", OPENING_SIZE[c]) for c in sizes}
        order = sorted(sizes, key=lambda c: OPENING_SIZE[c])
        falls = all(pk[a] >= pk[b] for a, b in zip(order, order[1:]))
        big = [c for c in order if OPENING_SIZE[c] >= B_OPEN / 8]

        def spread(peak):  # of peak x resolved width from b/8 up: 1 where the peak goes as 1/size
            prod = [peak[c] * width[c] for c in big]
            return (max(prod) / min(prod)) if prod and min(prod) > 0 else float("nan")

        pk_e = {c: early(c, "v_air_deck0") for c in sizes}
        spread_all, spread_e = spread(pk), spread(pk_e)
        out.append({"id": "c", "finding": "the deck-opening centre velocity falls as the opening grows, its peak ~ "
                                          "1/size above b/8 (Fig. 16)",
                    "measured": "peak air velocity out of the deck opening: " + ", ".join(
                        f"case {c} ({OPENING_SIZE[c]:g} m, {width[c]:g} m as resolved) {pk[c]:.2f} m/s" for c in order)
                        + f"; peak x resolved width from b/8 up spreads by a factor {spread_all:.2f}; over t <= "
                          f"{EARLY_PEAK_T:g} s (the broadside opening closes): " + ", ".join(
                              f"{pk_e[c]:.2f}" for c in order) + f" m/s, spread {spread_e:.2f}",
                    "holds": bool(falls and spread_all < 1.5)})
        t_max = [rows[c][0]["t_heel_max1"] for c in sizes]
        t0 = np.nanmin(t_max) if np.isfinite(t_max).any() else float("nan")
        if np.isfinite(t0):
            tt = np.linspace(0.0, t0, 50)
            hs = np.array([np.interp(tt, rows[c][1]["body"]["time"], heel_deg(rows[c][1]["body"])) for c in sizes])
            fs = np.array([np.interp(tt, rows[c][1]["flood"]["t"], rows[c][1]["flood"]["area_water"]) for c in sizes])
            hmax = np.abs(hs).max()
            out.append({"id": "d", "finding": "heel and flood of cases 3-6 nearly coincide before the first maximum "
                                              "heel (Figs 17-18)",
                        "measured": f"before t = {t0:.2f} s: heel spread {np.ptp(hs, axis=0).max():.2f} deg (of "
                                    f"{hmax:.1f}), flood spread {np.ptp(fs, axis=0).max():.2f} m^2 (of "
                                    f"{np.abs(fs).max():.1f})",
                        "holds": bool(np.ptp(hs, axis=0).max() < 0.15 * hmax
                                      and np.ptp(fs, axis=0).max() < 0.15 * max(np.abs(fs).max(), 1e-9))})
    if have("4", "7"):
        v4 = rows["4"][0].get("peak_v_air_deck0", float("nan"))
        v7 = rows["7"][0].get("peak_v_air_deck1", float("nan"))  # the centre one of three
        w4 = sum(v for k, v in (rows["4"][0].get("openings_resolved_m") or {}).items() if k.startswith("deck"))
        w7 = sum(v for k, v in (rows["7"][0].get("openings_resolved_m") or {}).items() if k.startswith("deck"))
        out.append({"id": "e", "finding": "three openings give a smaller centre velocity than one of the same total "
                                          "width (Fig. 21)",
                    "measured": f"peak air velocity at the centre opening: one of b/4 {v4:.2f} m/s, the centre one of "
                                f"three b/12 {v7:.2f} m/s (total widths as resolved {w4:g} and {w7:g} m); over t <= "
                                f"{EARLY_PEAK_T:g} s: {early('4', 'v_air_deck0'):.2f} and "
                                f"{early('7', 'v_air_deck1'):.2f} m/s",
                    "holds": bool(v7 < v4)})
    if have("2"):
        tp = rows["2"][0].get("t_pocket", float("nan"))
        out.append({"id": "f", "finding": "an air pocket forms once the broadside opening is submerged (Fig. 14, "
                                          "t ~ 13-14 s)",
                    "measured": f"a trapped pocket of >= 1 m^2 from t = {tp:.2f} s on (for 1 s at least); "
                                f"{rows['2'][0]['pocket_area_end']:.2f} m^2 at the end" if np.isfinite(tp)
                    else "no trapped pocket of >= 1 m^2 lasting 1 s",
                    "holds": bool(np.isfinite(tp))})
    return out


def _against(ref, run, ref_area=1.0, area=1.0, n=300):
    """``run``'s series against ``ref``'s on the time both have: (t, ref's heel, |heel difference|, ref's water in
    the hold / ``ref_area``, |difference of water / area|); the last two None where either has no flooding."""
    t_end = min(ref["body"]["time"][-1], run["body"]["time"][-1])
    tt = np.linspace(0.0, t_end, n)
    heel_ref = np.interp(tt, ref["body"]["time"], heel_deg(ref["body"]))
    dheel = np.abs(np.interp(tt, run["body"]["time"], heel_deg(run["body"])) - heel_ref)
    if "flood" not in ref or "flood" not in run:
        return tt, heel_ref, dheel, None, None
    flood_ref = np.interp(tt, ref["flood"]["t"], ref["flood"]["area_water"]) / ref_area
    dflood = np.abs(np.interp(tt, run["flood"]["t"], run["flood"]["area_water"]) / area - flood_ref)
    return tt, heel_ref, dheel, flood_ref, dflood


def hold_area(case, variant, dx) -> float:
    """The hold's area [m^2] of the case's hull at ``dx`` (the plating is a number of particle rows, so the hold
    grows as dx falls)."""
    import tempfile

    from ..plugins import get_registry

    hull = scene_for(case, variant, dx, 1.0, tempfile.gettempdir()).bodies[0]
    return float(get_registry().create("body", hull).hold_area(dx))


def convergence(data: dict) -> list[dict]:
    """Each case and variant run at two or more dx (``data``: {(variant, dx, case): (row, series)}), against its
    finest level: the first maximum heel, the heel to the other side after it, the water in the hold as a fraction
    of the hold (which grows as dx falls), and how far each coarser level's heel and flood fraction are from the
    finest's up to the finest's first maximum and over the time both runs have."""
    out = []
    for v, c in sorted({(v, c) for v, _, c in data}):
        dxs = sorted(dx for vv, dx, cc in data if (vv, cc) == (v, c))
        if len(dxs) < 2:
            continue
        fine = data[(v, dxs[0], c)]
        t1 = fine[0]["t_heel_max1"]
        areas = {dx: hold_area(c, v, dx) for dx in dxs}
        levels = []
        for dx in dxs:
            row, ser = data[(v, dx, c)]
            lev = {"dx": dx, "hold_area": areas[dx], "t_end": float(ser["body"]["time"][-1]),
                   "heel_max1": row["heel_max1"], "t_heel_max1": row["t_heel_max1"],
                   "heel_min_after": row["heel_min_after"], "dzG_t6": row.get("dzG_t6", float("nan"))}
            for when in (4.0, 6.0, 10.0):
                lev[f"flood_frac_t{when:g}"] = row.get(f"flood_t{when:g}", float("nan")) / areas[dx]
            if dx != dxs[0]:
                tt, _, dh, _, df = _against(fine[1], ser, areas[dxs[0]], areas[dx])
                early = tt <= t1 if np.isfinite(t1) else np.zeros(len(tt), bool)
                lev["heel_diff_to_max1_deg"] = float(dh[early].max()) if early.any() else float("nan")
                lev["heel_diff_max_deg"] = float(dh.max())
                if df is not None:
                    lev["flood_frac_diff_to_max1"] = float(df[early].max()) if early.any() else float("nan")
                    lev["flood_frac_diff_max"] = float(df.max())
                lev["t_common"] = float(tt[-1])
            levels.append(lev)
        out.append({"case": c, "variant": v, "reference_dx": dxs[0], "levels": levels})
    return out


def convergence_line(conv: dict) -> str:
    """One printed line of :func:`convergence`'s entry."""
    def g(x, fmt):
        return format(x, fmt) if isinstance(x, (int, float)) and np.isfinite(x) else "-"

    ls = conv["levels"]
    head = (f"convergence: case {conv['case']} {conv['variant']}, dx = "
            + " / ".join(f"{lv['dx']:g}" for lv in ls) + " m: hold " + " / ".join(g(lv["hold_area"], ".1f") for lv in ls)
            + " m^2; first maximum heel " + " / ".join(f"{g(lv['heel_max1'], '.2f')} deg ({g(lv['t_heel_max1'], '.2f')} s)"
                                                       for lv in ls)
            + "; heel to the other side after it " + " / ".join(g(lv["heel_min_after"], ".1f") for lv in ls) + " deg"
            + "; water / hold at 4, 6, 10 s " + " / ".join(
                ", ".join(g(lv[f"flood_frac_t{w}"], ".3f") for w in (4, 6, 10)) for lv in ls))
    diffs = [f"dx = {lv['dx']:g} m (to t = {lv['t_common']:.1f} s): heel within {g(lv['heel_diff_to_max1_deg'], '.2f')} "
             f"deg up to dx = {conv['reference_dx']:g} m's first maximum, {g(lv['heel_diff_max_deg'], '.1f')} deg in all"
             + (f"; water / hold within {g(lv['flood_frac_diff_to_max1'], '.3f')} and "
                f"{g(lv['flood_frac_diff_max'], '.3f')}" if "flood_frac_diff_max" in lv else "")
             for lv in ls[1:]]
    return head + "; against the finest: " + "; ".join(diffs)


# --------------------------------------------------------------------------- the command
def validate(dxs, cases, variants, end=15.0, out="out/validate-cabin", progress=True, dry_run=False, max_cost=None,
             widths=None, air_tops=None, overrides=None, resume_changed=False, records=None):
    """Print the cost of every run ("case N"), run what is missing (continuing from checkpoints), then tabulate,
    check the findings and chart every run there is. ``widths`` and ``air_tops`` (lists) run each case in each
    domain width and air layer and report how much the heel and the flood change (the first is the reference).
    ``records`` (a folder): a run of the scenes' own width and air layer whose folder in ``out`` holds no finished
    run is taken from its record there (:func:`write_record`: its row, summary and curves) instead of being run,
    and the record of every such run finished in ``out`` is written there."""
    from ..runner import raise_if_signalled, run_scene
    from .dam_break import skip_note

    out = Path(out)
    extents = [(w, a) for w in (widths or [DEFAULT_WIDTH]) for a in (air_tops or [DEFAULT_AIR_TOP])]
    cost, standing = {}, {}  # standing: the records that stand in for missing runs, read once
    for v in variants:
        for dx in dxs:
            for c in cases:
                for width, air_top in extents:
                    n, steps = estimate(c, v, dx, end, _given(width, DEFAULT_WIDTH), _given(air_top, DEFAULT_AIR_TOP),
                                        overrides)
                    key = (v, dx, c, width, air_top)
                    cost[key] = n * steps
                    own = (width, air_top) == (DEFAULT_WIDTH, DEFAULT_AIR_TOP)
                    where = "" if own else f" (width {width:g} m, air to {air_top:g} m)"
                    d = run_dir(out, v, dx, c, width, air_top)
                    if not needs_run(d, end):
                        state = f"; finished in {d}, not run again"
                    elif own and (rec := _standing_record(records, v, dx, c, end)) is not None:
                        standing[key] = rec
                        state = f"; from its record {record_path(records, v, dx, c)}, not run"
                    else:
                        state = "; continues from its checkpoint" if (d / "checkpoint.npz").exists() else ""
                    print(f"plan: case {c} ({CASES[c][2]}){where}, {v}, dx = {dx:g} m: {n} particles x {steps} steps = "
                          f"{n * steps:.3g} particle-steps ({time_note(n * steps, *_rate_dirs(out, v, dx, c, records))})"
                          f"{state}")
    if dry_run:
        return None
    table, skipped, data, other = [], [], {}, {}
    for v in variants:
        for dx in dxs:
            for c, (width, air_top) in itertools.product(cases, extents):
                key = (v, dx, c, width, air_top)
                d = run_dir(out, v, dx, c, width, air_top)
                own = (width, air_top) == (DEFAULT_WIDTH, DEFAULT_AIR_TOP)
                rec = record_path(records, v, dx, c) if records is not None and own else None
                missing = needs_run(d, end)
                if missing and key in standing:
                    row, series = standing[key]
                    print(f"case {c} ({v}, dx = {dx:g} m): from its record {rec} (its run's folder is not in {out})")
                    row = {**row, "source": str(rec)}
                    table.append(row)
                    data[(v, dx, c)] = (row, series)
                    continue
                if missing:
                    if max_cost and cost[key] > max_cost:
                        skipped.append({"case": c, "variant": v, "dx": dx, "width": width, "air_top": air_top,
                                        "not_run": skip_note(cost[key], max_cost, *_rate_dirs(out, v, dx, c, records))})
                        if not (d / "bodies.csv").exists():
                            continue
                    else:
                        scene = scene_for(c, v, dx, end, d, _given(width, DEFAULT_WIDTH),
                                          _given(air_top, DEFAULT_AIR_TOP), overrides)
                        st = run_scene(scene, progress=progress, resume=(d / "checkpoint.npz").exists(),
                                       label=f"case {c}", resume_changed=resume_changed)
                        raise_if_signalled(st, f"case {c} ({v}, dx = {dx:g} m)")
                st = json.loads((d / "summary.json").read_text()) if (d / "summary.json").exists() else {}
                row = {"case": c, "variant": v, "dx": dx, "width": width, "air_top": air_top, "what": CASES[c][2],
                       "particles": st.get("particles"),
                       "steps": st.get("steps"), "wall_s": st.get("wall_s_total", st.get("wall_s")),
                       "particle_steps_per_s": st.get("particle_steps_per_s_total", st.get("particle_steps_per_s")),
                       "stopped_by": (st.get("error") or "")[:80]}
                hull = json.loads((d / "scene.json").read_text())["bodies"][0] if (d / "scene.json").exists() else {}
                row["mass"], row["inertia"] = hull.get("mass"), hull.get("inertia")
                row.update(metrics(d, c))
                if (d / "scene.json").exists():
                    from ..plugins import get_registry

                    row["openings_resolved_m"] = get_registry().create("body", hull).resolved_openings(dx)
                table.append(row)
                series = load(d)
                if (width, air_top) == extents[0]:
                    data[(v, dx, c)] = (row, series)
                else:
                    other[(v, dx, c, width, air_top)] = series
                if rec is not None and not summary_short_of(st, end):
                    write_record(rec, {"variant": v, "dx": dx, "case": c}, row, series, st)
    checks = {}
    for v in variants:
        for dx in dxs:
            rows = {c: data[(v, dx, c)] for c in cases if (v, dx, c) in data}
            if rows:
                checks[f"{v} dx={dx:g}"] = findings(rows)
    conv = convergence(data)
    extent = []  # how much the heel and the flood change with the domain's width or the air layer
    for (v, dx, c, width, air_top), r in other.items():
        if (v, dx, c) not in data:
            continue
        tt, heel_ref, dheel, flood_ref, dflood = _against(data[(v, dx, c)][1], r)
        t_end = tt[-1]
        dh, hmax = dheel.max(), np.abs(heel_ref).max()
        t1 = data[(v, dx, c)][0]["t_heel_max1"]
        t1 = t1 if np.isfinite(t1) else t_end
        first = tt <= t1
        dh1 = dheel[first].max() if first.any() else 0.0
        row = {"case": c, "variant": v, "dx": dx, "reference": list(extents[0]), "width": width, "air_top": air_top,
               "t_end": float(t_end), "heel_diff_max_deg": float(dh), "heel_abs_max_deg": float(hmax),
               "t_heel_max1": float(t1), "heel_diff_to_max1_deg": float(dh1),
               "heel_max1_deg": float(data[(v, dx, c)][0]["heel_max1"])}
        if dflood is not None:
            row["flood_diff_max"] = float(dflood.max())
            row["flood_max"] = float(flood_ref.max())
        extent.append(row)
    out.mkdir(parents=True, exist_ok=True)
    _charts(out, data, conv)
    # the extent studies keep their own file, so that the cases' metrics.json is not overwritten by them
    name = "metrics.json" if extents == [(DEFAULT_WIDTH, DEFAULT_AIR_TOP)] else \
        "metrics_extent_w{}_air{}.json".format("-".join(f"{w:g}" for w in (widths or [DEFAULT_WIDTH])),
                                               "-".join(f"{a:g}" for a in (air_tops or [DEFAULT_AIR_TOP])))
    (out / name).write_text(json.dumps({"runs": table + skipped, "findings": checks, "extent": extent,
                                        "convergence": conv}, indent=1, default=float))
    for row in table:
        print(" ".join(f"{k}={val:.4g}" if isinstance(val, float) else f"{k}={val}" for k, val in row.items()))
    for m in skipped:
        print(f"case {m['case']} {m['variant']} dx = {m['dx']:g}: {m['not_run']}")
    print(markdown_table(table))
    for e in extent:
        print(f"extent: case {e['case']} {e['variant']} dx = {e['dx']:g}: width {e['width']:g} m, air to "
              f"{e['air_top']:g} m against {e['reference'][0]:g} m, {e['reference'][1]:g} m, to t = {e['t_end']:.1f} s: "
              f"heel differs by at most {e['heel_diff_to_max1_deg']:.2f} deg to the first maximum "
              f"({e['heel_max1_deg']:.1f} deg at {e['t_heel_max1']:.2f} s), {e['heel_diff_max_deg']:.2f} deg to the end "
              f"(of {e['heel_abs_max_deg']:.1f})"
              + (f", the flood by {e['flood_diff_max']:.2f} m^2 (of {e['flood_max']:.1f})" if "flood_max" in e else ""))
    for cv in conv:
        print(convergence_line(cv))
    for key, fs in checks.items():
        for f in fs:
            mark = {True: "holds", False: "DOES NOT HOLD", None: "n/a"}[f["holds"]]
            print(f"finding ({f['id']}) {key}: {mark}: {f['measured']}  [{f['finding']}]")
    return {"runs": table + skipped, "findings": checks, "extent": extent, "convergence": conv}


def markdown_table(table) -> str:
    """The runs as the table of docs/validation.md."""
    def f(v, fmt):
        return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, fmt)

    lines = ["| case | variant, dx | particles | steps | wall s | M p-s/s | first max heel (t) | heel to the other "
             "side after it | dz_G at 6 s | water in hold 4 / 6 / 10 s | peak air out of deck openings | pocket from |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in table:
        peaks = [f"{r[k]:.1f}" for k in sorted(r) if k.startswith("peak_v_air_deck")]
        lines.append(
            f"| {r['case']} ({r['what']}) | {r['variant']}, {r['dx']:g} m | {r['particles']} | {r['steps']} | "
            f"{f(r['wall_s'], '.0f')} | {f((r['particle_steps_per_s'] or 0) / 1e6, '.2f')} | "
            f"{f(r['heel_max1'], '.1f')} deg ({f(r['t_heel_max1'], '.2f')} s) | {f(r['heel_min_after'], '.1f')} deg | "
            f"{f(r['dzG_t6'], '.2f')} m | {f(r.get('flood_t4'), '.1f')} / {f(r.get('flood_t6'), '.1f')} / "
            f"{f(r.get('flood_t10'), '.1f')} m^2 | {', '.join(peaks) + ' m/s' if peaks else '-'} | "
            f"{f(r.get('t_pocket'), '.2f')}{' s' if np.isfinite(r.get('t_pocket', float('nan'))) else ''} |")
    return "\n".join(lines)


def _given(value, default):
    return None if value == default else value


# --------------------------------------------------------------------------- charts
def _charts(out: Path, data: dict, conv=()):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = sorted({(v, dx) for v, dx, _ in data})
    for v, dx in groups:
        runs = {c: data[(v, dx, c)][1] for vv, dd, c in data if (vv, dd) == (v, dx)}
        tag = f"{v}-dx{dx:g}"
        # Figs 11-13: with and without air
        if "1" in runs or "2" in runs:
            fig, axs = plt.subplots(1, 4, figsize=(17, 3.8))
            for c, lab in (("1", "case 1, no air"), ("2", "case 2, air")):
                if c not in runs:
                    continue
                b, f = runs[c]["body"], runs[c].get("flood")
                axs[0].plot(b["time"], heel_deg(b), label=lab)
                axs[1].plot(b["time"], b["x"] - b["x"][0], label=lab)
                axs[2].plot(b["time"], b["z"] - b["z"][0], label=lab)
                if f is not None:
                    axs[3].plot(f["t"], f["area_water"], label=lab)
            _finish(fig, axs, ["heel [deg] (+: to the opening)", "x_G - x_G0 [m]", "z_G - z_G0 [m]",
                               "water in the hold [m^2]"], ["Fig. 11", "Fig. 12a", "Fig. 12b", "Fig. 13"], tag,
                    out / f"fig11_13_air_{tag}.png", legend=8)
        # Figs 16-19: the deck opening's size
        sizes = [c for c in ("2", "3", "4", "5", "6") if c in runs]
        if any(c in OPENING_SIZE for c in sizes):
            fig, axs = plt.subplots(1, 5, figsize=(21, 3.8))
            for k, c in enumerate(sizes):
                b, f = runs[c]["body"], runs[c]["flood"]
                kw = {"label": f"case {c} ({CASES[c][2]})", "color": f"C{k}"}  # one colour per case in every panel
                axs[0].plot(b["time"], heel_deg(b), **kw)
                axs[1].plot(f["t"], f["area_water"], **kw)
                axs[2].plot(b["time"], b["vx"], **kw)
                axs[3].plot(b["time"], b["vz"], **kw)
                if "v_air_deck0" in f:
                    axs[4].plot(f["t"], f["v_air_deck0"], lw=0.8, **kw)
            _finish(fig, axs, ["heel [deg]", "water in the hold [m^2]", "v_x of G [m/s]", "v_z of G [m/s]",
                               "air velocity out of the deck opening [m/s]"],
                    ["Fig. 17", "Fig. 18", "Fig. 19a", "Fig. 19b", "Fig. 16"], tag,
                    out / f"fig16_19_opening_size_{tag}.png", legend=7)
        # Figs 21-22: one opening against three
        pair = [c for c in ("4", "7") if c in runs]
        if pair:
            fig, axs = plt.subplots(1, 3, figsize=(14, 3.8))
            for c in pair:
                b, f = runs[c]["body"], runs[c]["flood"]
                axs[0].plot(b["time"], heel_deg(b), label=f"case {c}")
                axs[1].plot(b["x"], b["z"], label=f"case {c}")
                for col in [k for k in f if k.startswith("v_air_deck")]:
                    axs[2].plot(f["t"], f[col], label=f"case {c} {col[6:]}")
            _finish(fig, axs, ["heel [deg]", "z_G [m]", "air velocity out [m/s]"], ["Fig. 22a", "Fig. 22b", "Fig. 21"],
                    tag, out / f"fig21_22_openings_{tag}.png", legend=7, xlabels=["t [s]", "x_G [m]", "t [s]"],
                    every_legend=True)
        with_snaps = [c for c in runs if _pvd(run_dir(out, v, dx, c) / "particles.pvd")]  # not from records
        for name, cs, times in (("fig10_snapshots", ("1", "2"), SNAPSHOT_TIMES),
                                ("fig14_pocket", ("2",), (12.0, 13.0, 14.0, 15.0)),
                                ("fig15_deck_openings", ("6", "5", "4", "3"), (5.0, 7.0)),
                                ("fig20_openings", ("4", "7"), (3.0, 6.0))):
            _snapshots(out, v, dx, [c for c in cs if c in with_snaps], times, f"{name}_{tag}.png")
    # the same case at several dx: heel, the water in the hold as a fraction of the hold, and the sinking
    for cv in conv:  # convergence()'s entries: the cases run at two or more dx
        v, c = cv["variant"], cv["case"]
        fig, axs = plt.subplots(1, 3, figsize=(14, 3.8))
        for lev in cv["levels"]:
            b, f = data[(v, lev["dx"], c)][1]["body"], data[(v, lev["dx"], c)][1].get("flood")
            lab = f"dx = {lev['dx']:g} m"
            axs[0].plot(b["time"], heel_deg(b), label=lab)
            if f is not None:
                axs[1].plot(f["t"], f["area_water"] / lev["hold_area"], label=lab)
            axs[2].plot(b["time"], b["z"] - b["z"][0], label=lab)
        _finish(fig, axs, ["heel [deg]", "water in the hold / the hold", "z_G - z_G0 [m]"],
                ["Fig. 11", "Fig. 13", "Fig. 12b"], f"{v}, case {c}", out / f"convergence_case{c}_{v}.png", legend=8)


def _finish(fig, axs, ylabels, titles, tag, path, legend, xlabels=None, every_legend=False):
    """Label, title and grid each panel against t (or ``xlabels``), a legend in the first (or in every one), and
    write the figure."""
    import matplotlib.pyplot as plt

    for k, (ax, yl, ttl) in enumerate(zip(axs, ylabels, titles)):
        ax.set(xlabel=(xlabels or ["t [s]"] * len(axs))[k], ylabel=yl, title=f"{ttl}-like ({tag})")
        ax.grid(alpha=0.3)
        if every_legend or k == 0:
            ax.legend(fontsize=legend)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _snapshots(out: Path, variant, dx, cases, times, filename):
    """The particles coloured by speed at ``times``, one row per case, from the nearest VTU snapshot (Figs 10, 14,
    15, 20; the paper's Fig. 15 is at 5.1 and 7.2 s, the snapshots here every 0.5 s)."""
    if not cases:
        return
    import matplotlib.pyplot as plt
    import meshio

    fig, axs = plt.subplots(len(cases), len(times), figsize=(3.4 * len(times) + 1.6, 3.7 * len(cases) + 0.4),
                            squeeze=False, layout="constrained")  # the colour bars beside the panels, no margin
    sc = sa = None
    for row, c in enumerate(cases):
        d = run_dir(out, variant, dx, c)
        snaps = _pvd(d / "particles.pvd")
        for col, when in enumerate(times):
            ax = axs[row, col]
            ax.set_title(f"case {c}, t = {when:g} s")
            ax.set_aspect("equal")
            ax.set_xlim(CENTRE_X - 14, CENTRE_X + 12)
            ax.set_ylim(-21, 8)  # down to the sea bed (z = -20 m)
            if not snaps or snaps[-1][0] < when - 0.3:
                continue
            t, f = min(snaps, key=lambda s: abs(s[0] - when))
            m = meshio.read(d / f)
            pts, vel = m.points, m.point_data["velocity"]
            kind = m.point_data["kind"]
            speed = np.hypot(vel[:, 0], vel[:, 1])
            water = (kind == 0) & (m.point_data["phase"] == 0)  # the scenes' first phase is the water
            air = (kind == 0) & ~water
            sc = ax.scatter(pts[water, 0], pts[water, 1], c=speed[water], s=0.4 * (dx / 0.1), cmap="jet", vmin=0,
                            vmax=6, rasterized=True)
            if air.any():  # the air in grey, darker where faster (to 12 m/s)
                sa = ax.scatter(pts[air, 0], pts[air, 1], c=speed[air], s=0.4 * (dx / 0.1), cmap="Greys", vmin=-2,
                                vmax=12, rasterized=True)
            ax.scatter(pts[kind == 2, 0], pts[kind == 2, 1], c="m", s=0.4 * (dx / 0.1), rasterized=True)
    if sc is not None:
        fig.colorbar(sc, ax=axs, shrink=0.9, aspect=30, label="water |v| [m/s]")
    if sa is not None:
        fig.colorbar(sa, ax=axs, shrink=0.9, aspect=30, label="air |v| [m/s]", ticks=range(0, 13, 2))
    fig.savefig(out / filename, dpi=90)
    plt.close(fig)


def _pvd(path: Path):
    """[(time, file), ...] of a ParaView collection."""
    import re

    if not path.exists():
        return []
    return [(float(t), f) for t, f in re.findall(r'timestep="([^"]+)"[^>]*file="([^"]+)"', path.read_text())]
