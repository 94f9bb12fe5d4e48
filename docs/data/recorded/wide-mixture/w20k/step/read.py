"""Read the flights of ``../../PREREGISTERED-step.md``: R1-R4 and the tables behind them.

    python read.py            # writes curve.csv, groups.csv, readings.csv, mechanism.csv
    python read.py figure PNG # the figure of curve.csv beside the run's own curves

``mechanism.csv`` (not registered: from ``explain.sh`` and ``margin.sh``, run after R4) says
which decisions the cliff flips, what the policy does at the input they share over the whole
run, and whose NMAC encounters it adds.

Every interval is a 95% percentile bootstrap over tables: 2,000 resamples, each condition's
tables drawn with replacement within that condition, the same draw for every model (the models
flew the same tables), seed 0.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
RUN = HERE.parent / "ema30k"
RESAMPLES = 2000
BEFORE, AFTER = ("839", "849"), ("859", "869")
ALPHAS = ("849", *(f"849+{a}" for a in (0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875)), "859")
GROUPS = {
    "icm-paper-v1 with DCB, C = 1-5": lambda n: n.startswith("icm-paper-v1 C=") and _c(n) <= 5,
    "icm-paper-v1 with DCB, C = 7-11": lambda n: n.startswith("icm-paper-v1 C=") and _c(n) >= 7,
    "icm-paper-v1 without DCB": lambda n: n.startswith("icm-paper-v1 no-DCB"),
    "merges-v1": lambda n: n.startswith("merges-v1"),
    "crossings-v1": lambda n: n.startswith("crossings-v1"),
}
COUNTS = ("flight_hours", "nmac_pair_steps", "nmac_encounters", "lowc_pair_steps")


def _c(name: str) -> int:
    return int(name.split("C=")[1].split()[0])


def load() -> tuple[pd.DataFrame, pd.Series]:
    """The flights (one row per model and table, tables in one order) and condition names."""
    probe = pd.read_csv(HERE / "probe.csv.gz", dtype={"update": str, "reference": str})
    probe["reference"] = probe["reference"].fillna("")
    probe = probe.sort_values(["update", "root", "table"], kind="stable").reset_index(drop=True)
    ev = pd.read_csv(RUN / "seed-1" / "eval.csv")
    names = ev.drop_duplicates("condition").set_index("condition")["name"]
    return probe, names


def weights(conditions: np.ndarray, seed: int = 0) -> np.ndarray:
    """(RESAMPLES, tables) counts of each table in each bootstrap resample."""
    rng = np.random.default_rng(seed)
    w = np.zeros((RESAMPLES, len(conditions)))
    for c in np.unique(conditions):
        idx = np.flatnonzero(conditions == c)
        w[:, idx] = rng.multinomial(len(idx), np.full(len(idx), 1 / len(idx)), size=RESAMPLES)
    return w


def per_model(probe: pd.DataFrame) -> dict[str, pd.DataFrame]:
    return {u: g.reset_index(drop=True) for u, g in probe.groupby("update", sort=False)}


def summed(models: dict[str, pd.DataFrame], labels: tuple[str, ...]) -> dict[str, np.ndarray]:
    return {k: sum(models[u][k].to_numpy(float) for u in labels) for k in COUNTS}


def ratio(w: np.ndarray, a: dict, b: dict, num: str, den: str, keep=None) -> tuple[float, ...]:
    """Point value and 95% interval of (a[num]/a[den]) / (b[num]/b[den]) over resamples."""
    keep = np.ones(len(a[num]), bool) if keep is None else keep

    def rate(x: dict, ww: np.ndarray) -> np.ndarray:
        return (ww @ (x[num] * keep)) / (ww @ (x[den] * keep))

    point = float(rate(a, np.ones((1, len(keep))))[0] / rate(b, np.ones((1, len(keep))))[0])
    boot = rate(a, w) / rate(b, w)
    lo, hi = np.nanpercentile(boot, [2.5, 97.5])
    return point, float(lo), float(hi)


def compute() -> dict[str, pd.DataFrame]:
    """Every table this script writes, by file name."""
    probe, names = load()
    models = per_model(probe)
    first = next(iter(models.values()))
    conditions = first["condition"].to_numpy()
    w = weights(conditions)
    ones = np.ones((1, len(conditions)))
    rows = []
    for u, g in models.items():
        x = {k: g[k].to_numpy(float) for k in COUNTS}
        fh = w @ x["flight_hours"]
        boot = (w @ x["nmac_pair_steps"]) / fh
        decisions = g[["slow", "hold", "up"]].to_numpy().sum()
        rows.append({
            "update": u,
            "tables": len(g),
            "nmac_per_fh": float((ones @ x["nmac_pair_steps"])[0] / (ones @ x["flight_hours"])[0]),
            "nmac_per_fh_lo": float(np.percentile(boot, 2.5)),
            "nmac_per_fh_hi": float(np.percentile(boot, 97.5)),
            "nmac_encounters_per_fh": x["nmac_encounters"].sum() / x["flight_hours"].sum(),
            "nmac_intervals_per_encounter": x["nmac_pair_steps"].sum() / x["nmac_encounters"].sum(),
            "lowc_per_fh": x["lowc_pair_steps"].sum() / x["flight_hours"].sum(),
            "airborne_delay_s": g["airborne_delay_s"].mean(),
            "slow_share": g["slow"].sum() / decisions,
            "hold_share": g["hold"].sum() / decisions,
            "up_share": g["up"].sum() / decisions,
            "reference": g["reference"].iloc[0],
            "differ_share": g["differ"].sum() / decisions if g["reference"].iloc[0] else np.nan,
        })
    curve = pd.DataFrame(rows)

    a, b = summed(models, AFTER), summed(models, BEFORE)
    group_rows = []
    for group, member in GROUPS.items():
        keep = np.array([member(names[c]) for c in conditions])
        r = ratio(w, a, b, "nmac_pair_steps", "flight_hours", keep)
        e = ratio(w, a, b, "nmac_encounters", "flight_hours", keep)
        group_rows.append({
            "group": group, "conditions": int(sum(member(n) for n in names)),
            "nmac_before": (b["nmac_pair_steps"] * keep).sum() / (b["flight_hours"] * keep).sum(),
            "nmac_after": (a["nmac_pair_steps"] * keep).sum() / (a["flight_hours"] * keep).sum(),
            "ratio": r[0], "ratio_lo": r[1], "ratio_hi": r[2],
            "encounter_ratio": e[0], "encounter_ratio_lo": e[1], "encounter_ratio_hi": e[2],
        })

    readings = []
    r1 = ratio(w, a, b, "nmac_pair_steps", "flight_hours")
    verdict = "real" if r1[1] > 1.25 else "not shown" if r1[1] <= 1 <= r1[2] else "small"
    readings.append(("R1 NMAC/fh, 859+869 over 839+849", *r1, verdict))
    enc = ratio(w, a, b, "nmac_encounters", "flight_hours")
    dur = ratio(w, a, b, "nmac_pair_steps", "nmac_encounters")
    up_e, up_d = enc[1] > 1, dur[1] > 1
    holds_e, holds_d = enc[1] <= 1 <= enc[2], dur[1] <= 1 <= dur[2]
    if up_e and up_d:
        v2 = "both"
    elif up_e and holds_d:
        v2 = "more encounters"
    elif up_d and holds_e:
        v2 = "longer encounters"
    else:
        v2 = "neither as registered"
    readings.append(("R2 NMAC encounters/fh, same ratio", *enc, v2))
    readings.append(("R2 NMAC intervals per encounter, same ratio", *dur, v2))
    pairs = curve.dropna(subset=["differ_share"]).set_index("update")["differ_share"]
    pair = float(pairs["849"])
    others = pairs.drop("849")
    v3 = (
        "an unusual change in decisions" if pair > others.max()
        else "an ordinary one" if pair < pairs.median()
        else "neither as registered"
    )
    readings.append((
        "R3 share of decisions 849 and 859 differ on (others' median, max)",
        pair, float(pairs.median()), float(others.max()), v3,
    ))
    line = curve.set_index("update").loc[list(ALPHAS), "nmac_per_fh"].to_numpy()
    rise = line[-1] - line[0]
    biggest = float(np.diff(line).max())
    v4 = "no rise" if rise <= 0 else "cliff" if biggest >= 0.5 * rise else "ramp"
    readings.append(("R4 largest 1/8 step over the rise 849 to 859", biggest, rise, np.nan, v4))
    flown = curve[~curve["update"].str.contains(r"\+")].copy()
    flown["row"] = flown["update"].astype(int)
    flown = flown.sort_values("row")
    at = int(flown["nmac_per_fh"].to_numpy().argmin())
    best = flown["nmac_per_fh"].iloc[at]
    later = flown["nmac_per_fh"].iloc[at + 1 :].max() if at + 1 < len(flown) else np.nan
    readings.append((
        "beside: rule on set L (later max over best; best row)",
        later / best, best, float(flown["row"].iloc[at]),
        "keeps" if later <= 2 * best else "breaks",
    ))
    return {
        "curve.csv": curve,
        "groups.csv": pd.DataFrame(group_rows),
        "readings.csv": pd.DataFrame(readings, columns=["reading", "value", "lo", "hi", "verdict"]),
        "mechanism.csv": mechanism(),
        "intervention.csv": intervention(probe, curve),
    }


def tables() -> None:
    for name, frame in compute().items():
        frame.to_csv(HERE / name, index=False, float_format="%.6g")
        print(name, frame.to_string(), sep="\n")



def mechanism() -> pd.DataFrame:
    """The facts of ``mechanism.csv`` from ``flips.csv.gz``, ``margin.csv``, ``encounters.csv``."""
    flips = pd.read_csv(HERE / "flips.csv.gz")
    flipped, every = flips[flips["kind"] == "flip"], flips[flips["kind"] == "all"]
    own = [c for c in flips.columns if c.startswith("own_")]
    lone = flipped[flipped["intruders"] == 0]
    hold_up = flipped["ref"] == 2
    top = lone.groupby(own).size()
    at = flipped[own].apply(tuple, axis=1) == top.idxmax()
    margin = pd.read_csv(HERE / "margin.csv", dtype={"update": str})
    kept = margin[~margin["update"].str.contains(r"\+")].reset_index(drop=True)
    changes = np.flatnonzero(np.diff(kept["greedy"].to_numpy()) != 0)
    rows = kept["update"].astype(int)
    before = kept[(rows >= 599) & (rows <= 849)]
    line = margin.set_index("update").loc[list(ALPHAS)]
    sign = np.flatnonzero(np.diff(np.sign(line["up_minus_hold"].to_numpy())) != 0)
    enc = pd.read_csv(HERE / "encounters.csv")
    icm = enc["route_a"].str.startswith("icm-paper-v1/")
    pair = enc["route_a"].str[-1] + enc["route_b"].str[-1]
    low = enc["condition"] <= 8  # icm-paper-v1 with DCB at C = 1, 3, 5 (conditions 0-8)
    ud = enc[icm & pair.isin(["UD", "DU"]) & low]
    after = ud[ud["update"] == "849+0.375"]
    shape = after.assign(
        gap=(after["departure_s_a"] - after["departure_s_b"]).round(2),
        closest=after["min_distance_m"].round(1),
    ).groupby(["cruise_speed_kt_a", "cruise_speed_kt_b", "gap", "closest"]).size()
    value = top.idxmax()
    facts = [
        ("decisions flown (849+0.375 on root 90000)", every["decisions"].sum()),
        ("decisions 849+0.25 would take otherwise", len(flipped)),
        ("of those, hold instead of speed-up", int(((flipped["fly"] == 1) & hold_up).sum())),
        ("of those flips, with no intruder", len(lone)),
        ("of those flips, at one input", int(at.sum())),
        ("that input: distance to goal (route fraction)", value[own.index("own_distance_to_goal")]),
        ("that input: speed (scaled; 66 kt is 0.9333)", value[own.index("own_speed")]),
        ("that input: heading sin (route D, from N_9)", value[own.index("own_heading_sin")]),
        ("kept models whose greedy advisory there changes (of 93 pairs)", len(changes)),
        ("the change, after row", int(kept["update"].iloc[changes[0]])),
        ("p(speed-up) there, highest of rows 599-849", before["p_up"].max()),
        ("that highest, at row", int(before["update"].iloc[int(before["p_up"].argmax())])),
        ("p(speed-up) there, row 849", float(kept.set_index("update").loc["849", "p_up"])),
        ("p(speed-up) there, row 859", float(kept.set_index("update").loc["859", "p_up"])),
        ("alpha step where hold overtakes speed-up (1/8 steps from 0)", int(sign[0]) + 1),
        *(
            (f"U-D NMAC encounters, C = 1-5 with DCB, {u}", int((ud["update"] == u).sum()))
            for u in ("849", "849+0.25", "849+0.375", "859")
        ),
        ("of 849+0.375's, in the one commonest geometry", int(shape.max())),
        ("that geometry: cruise kt of the U flight", shape.idxmax()[0]),
        ("that geometry: cruise kt of the D flight", shape.idxmax()[1]),
        ("that geometry: U departs after D by (s)", shape.idxmax()[2]),
        ("that geometry: closest approach (m)", shape.idxmax()[3]),
        ("tables with such an encounter (of 180)", after["episode"].nunique()),
        *passages(after),
    ]
    return pd.DataFrame(facts, columns=["fact", "value"])


def intervention(probe: pd.DataFrame, curve: pd.DataFrame) -> pd.DataFrame:
    """The addendum's intervention (``force.csv``): each forced flight's NMAC/fh on set L, how
    far it moved toward the other row, whether the controls are the probe's flights, and the
    registered verdict (the same on every row)."""
    force = pd.read_csv(HERE / "force.csv", dtype={"update": str})
    own = probe.groupby(["update", "root"])[["nmac_pair_steps", "flight_hours"]].sum()
    ci = curve.set_index("update")
    rows = []
    for (u, adv), g in force.groupby(["update", "forced"], sort=False):
        rate = g["nmac_pair_steps"].sum() / g["flight_hours"].sum()
        other = "849" if u == "859" else "859"
        mine, theirs = ci.loc[u, "nmac_per_fh"], ci.loc[other, "nmac_per_fh"]
        control = bool(g["changed_decisions"].sum() == 0)
        same = all(
            own.loc[(u, r), "nmac_pair_steps"] == n
            and abs(own.loc[(u, r), "flight_hours"] / h - 1) < 1e-4
            for r, n, h in zip(g["root"], g["nmac_pair_steps"], g["flight_hours"], strict=True)
        )
        rows.append({
            "update": u, "forced": int(adv), "control": control, "as_probe": same,
            "forced_decisions": int(g["forced_decisions"].sum()),
            "changed_decisions": int(g["changed_decisions"].sum()),
            "nmac_per_fh": rate, "own_nmac_per_fh": mine, "other_nmac_per_fh": theirs,
            "moved_share": (rate - mine) / (theirs - mine),
            "in_other_interval": bool(
                ci.loc[other, "nmac_per_fh_lo"] <= rate <= ci.loc[other, "nmac_per_fh_hi"]
            ),
        })
    table = pd.DataFrame(rows)
    cases = table[~table["control"]]
    if not table[table["control"]]["as_probe"].all():
        verdict = "not read (controls differ from the probe)"
    elif cases["in_other_interval"].all():
        verdict = "the one decision is the step"
    elif (cases["moved_share"] >= 0.5).all():
        verdict = "part of it"
    else:
        verdict = "not the step"
    return table.assign(verdict=verdict)


def passages(encounters: pd.DataFrame) -> list[tuple[str, float]]:
    """When the two flights of each U-D encounter would pass N_1 and N_2 at cruise speed, in
    seconds past a multiple of the 200-s DCB window (route geometry from the scenario)."""
    from deconflict.airspace.scenarios import load_scenario
    from deconflict.units import KT_TO_MPS

    network = load_scenario("icm-paper-v1")
    offsets = network.resource_offsets_m()  # (routes, resources): U, D, C x N_1, N_2
    out, at_n2 = [], []
    for side in ("a", "b"):
        route = encounters[f"route_{side}"].str[-1].iloc[0]
        row = network.route_ids.index(route)
        speed = encounters[f"cruise_speed_kt_{side}"] * KT_TO_MPS
        for j, res in enumerate(network.resource_ids):
            passage = encounters[f"departure_s_{side}"] + offsets[row, j] / speed
            out.append((
                f"{route} flight's nominal passage of {res}, s past a window (median)",
                float((passage % 200).median()),
            ))
            if res == "N_2":
                at_n2.append(passage)
    gap = float((at_n2[0] - at_n2[1]).abs().max())
    out.append(("largest gap between the two nominal N_2 passages (s)", gap))
    return out


def _bars(rows: pd.DataFrame) -> list[pd.Series]:
    mid = rows["nmac_per_fh"]
    return [mid - rows["nmac_per_fh_lo"], rows["nmac_per_fh_hi"] - mid]


def figure(png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curve = pd.read_csv(HERE / "curve.csv", dtype={"update": str})
    log = pd.read_csv(RUN / "seed-1" / "log.csv").dropna(subset=["eval_nmac_per_fh"])
    fresh = pd.read_csv(RUN / "curve-s1.csv")
    kept = curve[~curve["update"].str.contains(r"\+")].copy()
    kept["row"] = kept["update"].astype(int)
    kept = kept.sort_values("row")
    best, kept = kept[kept["row"] == 699], kept[kept["row"] > 699]
    fig, (ax, bx, cx) = plt.subplots(
        1, 3, figsize=(15, 4), gridspec_kw={"width_ratios": [2, 1, 1.4]}
    )
    late = log[log["update"] >= 690]
    ax.plot(late["update"], late["eval_nmac_per_fh"], "o-", ms=3, label="own 270 selection tables")
    f = fresh[fresh["update"] - 1 >= 690]
    ax.plot(
        f["update"] - 1, f["eval_nmac_per_fh"], "s-", ms=3, label="270 fresh tables (root 80000)"
    )
    ax.errorbar(
        kept["row"], kept["nmac_per_fh"], yerr=_bars(kept),
        fmt="D-", ms=4, capsize=2, color="k", label="2,160 fresh tables (roots 90000-90003), 95%",
    )
    ax.errorbar(
        best["row"], best["nmac_per_fh"], yerr=_bars(best), fmt="D", ms=4, capsize=2, color="k"
    )
    ax.axvline(854, color="grey", lw=0.8, ls=":")
    ax.set_xlabel("update (row of log.csv)")
    ax.set_ylabel("NMAC intervals per flight hour")
    ax.set_title("ema30k seed 1: the late step")
    ax.legend(fontsize=8)
    line = curve.set_index("update").loc[list(ALPHAS)]
    alpha = np.linspace(0, 1, len(ALPHAS))
    bx.errorbar(
        alpha, line["nmac_per_fh"], yerr=_bars(line),
        fmt="o-", ms=4, capsize=2, color="k",
    )
    bx.set_xlabel("α: weights (1 - α) θ849 + α θ859")
    bx.set_ylabel("NMAC intervals per flight hour (2,160 tables)")
    bx.set_title("along the straight line")
    margin = pd.read_csv(HERE / "margin.csv", dtype={"update": str})
    margin = margin[~margin["update"].str.contains(r"\+")]
    row = margin["update"].astype(int)
    cx.plot(row, margin["p_up"], label="speed-up")
    cx.plot(row, margin["p_hold"], label="hold")
    cx.plot(row, margin["p_slow"], label="slow-down")
    cx.axvline(854, color="grey", lw=0.8, ls=":")
    cx.set_xlabel("update (row of log.csv)")
    cx.set_ylabel("probability")
    cx.set_title("a lone 66-kt departure on D, first decision", fontsize=10)
    cx.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=110)


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "figure":
        figure(Path(sys.argv[2]))
    else:
        tables()
