"""`kite-mj report DIR`: a grid's REPORT.md and figures from its run directories.

Reads each cell's run.json, log.csv, champion.json and assessment.json; no
evolution is re-run. (Figs. 4 and 5 re-fly the best champion for 42 s and
120 s, which is cheap and deterministic.) Conditions and claims are matched
by the condition names of the paper-claims study (CLAIMS); a grid without
some of them gets the rows it can fill.
"""

from __future__ import annotations

import csv
import json
import math
import pathlib

import numpy as np
from scipy.stats import rankdata

from kite_mj import rundir
from kite_mj.grid import Grid, GRID_FILE
from kite_mj.sim import steps as to_steps
from kite_mj.stats import (bootstrap_median_difference, fisher_exact, holm, mann_whitney, mcnemar_exact,
                           wilcoxon_signed_rank, wilson_interval)

FORCE = "gusty.trial_line_force"  # the held-out force as evolution scores it: zero after a crash
# (claim, condition A, condition B, metric, which side is expected to be larger). The paper's claims
# in its words; where the claim is about force, the loops flown are shown beside it (a loop earns force
# too: kite_mj.analysis counts loops apart from figure-eights).
CLAIMS = (
    ("the DTRNN \"found the best solutions\" (section 3): champion force", "dtrnn-line-gusty",
     "ctrnn-line-gusty", FORCE, "A"),
    ("the DTRNN \"found the best solutions\": robust figure-eights", "dtrnn-line-gusty", "ctrnn-line-gusty",
     "robust", "A"),
    ("starting CTRNNs at the centre-crossing condition helps them (the paper's guess why CTRNN lost): force",
     "ctrnn-cc-line-gusty", "ctrnn-line-gusty", FORCE, "A"),
    ("centre-crossing helps CTRNNs: fewer crashes on the gusty test set", "ctrnn-cc-line-gusty",
     "ctrnn-line-gusty", "gusty.crash_rate", "B"),
    ("line-force fitness gives \"significantly more figure repetitions\" than total force",
     "dtrnn-line-gusty", "dtrnn-total-gusty", "gusty.cycles_per_42s", "A"),
    ("controllers evolved in constant wind \"crashed in slight gusts\"", "dtrnn-line-constant",
     "dtrnn-line-gusty", "light.crash_rate", "A"),
    ("gust training matters: robust figure-eights", "dtrnn-line-gusty", "dtrnn-line-constant", "robust", "A"),
)
# Not the paper's claims: questions the study asks beyond it.
BEYOND = (
    ("the microbial GA against CMA-ES, same budget, first protocol (one trace a generation): force",
     "dtrnn-line-gusty", "cmaes-dtrnn-line-gusty", FORCE, "A"),
    ("the microbial GA against CMA-ES, first protocol: robust figure-eights", "dtrnn-line-gusty",
     "cmaes-dtrnn-line-gusty", "robust", "A"),
    ("the microbial GA against CMA-ES, fair protocol (the GA's traces; the mean a candidate): force",
     "dtrnn-line-gusty", "cmaes-fair-dtrnn-line-gusty", FORCE, "A"),
    ("the microbial GA against CMA-ES, fair protocol: robust figure-eights", "dtrnn-line-gusty",
     "cmaes-fair-dtrnn-line-gusty", "robust", "A"),
    ("the fair protocol gives CMA-ES more force than the first", "cmaes-fair-dtrnn-line-gusty",
     "cmaes-dtrnn-line-gusty", FORCE, "A"),
)
ALPHA = 0.05
MIN_RUNS = 2  # a condition with fewer finished runs is listed, not tested


def load_runs(root: pathlib.Path) -> dict[str, list[dict]]:
    """Condition (or continuation) -> its finished runs, in seed order."""
    grid = Grid.load(pathlib.Path(root) / GRID_FILE)
    runs: dict[str, list[dict]] = {}
    for cell in grid.cells():
        d = cell.directory(root)
        if not (d / rundir.ASSESSMENT).exists():
            continue
        if cell.config.get("task", "figure8") != "figure8":
            raise ValueError(f"{d} is a {cell.config['task']} run: kite-mj report covers figure-eight grids "
                             "(for pumping runs: scripts/pumping_report.py)")
        with open(d / rundir.LOG, newline="", encoding="utf-8") as f:
            log = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
        assessment = json.loads((d / rundir.ASSESSMENT).read_text(encoding="utf-8"))
        if "trial_line_force" not in assessment["gusty"]:
            raise ValueError(f"{d}/assessment.json predates the crash-aware force: "
                             f"python scripts/reassess.py {root}")
        runs.setdefault(cell.name, []).append({
            "seed": cell.seed, "dir": d, "log": log, "source": cell.source,
            "champion": json.loads((d / rundir.CHAMPION).read_text(encoding="utf-8")),
            "assessment": assessment,
            "run": json.loads((d / rundir.RUN).read_text(encoding="utf-8")),
        })
    return runs


def metric(run: dict, name: str) -> float:
    if name == "robust":
        return float(run["assessment"]["robust_figure_eights"])
    wind, key = name.split(".")
    return float(run["assessment"][wind][key])


def _median_iqr(values, of: int | None = None) -> str:
    """Median (interquartile range) of the finite values; ', n = k' when values were missing."""
    v = np.asarray([x for x in values if np.isfinite(x)], float)
    if not len(v):
        return "-"
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    text = f"{med:.2f} ({q1:.2f}-{q3:.2f})" if abs(med) < 10 else f"{med:.0f} ({q1:.0f}-{q3:.0f})"
    return text + (f", n = {len(v)}" if of is not None and len(v) < of else "")


def is_looper(run: dict) -> bool:
    """A champion that flies more loops than figure-eights on the gusty test set."""
    g = run["assessment"]["gusty"]
    return g["loops"] * 42.0 / g["seconds"] > g["cycles_per_42s"]


def fig5_return(rs: list[dict]) -> str:
    """Median return over the champions with one (n of them), and the champions parked in phase A."""
    values = [metric(r, "fig5.return_deg") for r in rs]
    parked = sum(1 for r in rs if r["assessment"]["fig5"].get("return_n", 1) == 0
                 and r["assessment"]["fig5"].get("parked", 0) > 0)
    text = _median_iqr(values)
    n = sum(np.isfinite(v) for v in values)
    return f"{text}; n = {n}" + (f", {parked} parked" if parked else "")


def _late_crashes(log: list[dict], width: int = 20) -> float:
    """Share of the training trials that crashed in the run's last `width` generations."""
    rows = log[-width:]
    trials = sum(r["trials"] for r in rows)
    return sum(r["crashes"] for r in rows) / trials if trials else math.nan


def condition_table(runs: dict[str, list[dict]]) -> list[str]:
    lines = ["| condition | runs | robust figure-eights (95 % Wilson) | crash rate gusty / light / storm | "
             "cycles per 42 s (gusty) | loops per 42 s (gusty); loopers | line force over the trial, N (gusty) | "
             "line force over the time flown, N (gusty) | fig5 completion | fig5 return (deg); champions | "
             "training trials crashed, last 20 generations |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, rs in runs.items():
        k = sum(r["assessment"]["robust_figure_eights"] for r in rs)
        lo, hi = wilson_interval(k, len(rs))
        crash = " / ".join(_median_iqr([metric(r, f"{w}.crash_rate") for r in rs]) for w in ("gusty", "light", "storm"))
        loops = [metric(r, "gusty.loops") * 42.0 / r["assessment"]["gusty"]["seconds"] for r in rs]
        lines.append(f"| {name} | {len(rs)} | {k}/{len(rs)} ({lo:.2f}-{hi:.2f}) | {crash} | "
                     f"{_median_iqr([metric(r, 'gusty.cycles_per_42s') for r in rs])} | "
                     f"{_median_iqr(loops)}; {sum(map(is_looper, rs))} of {len(rs)} | "
                     f"{_median_iqr([metric(r, FORCE) for r in rs])} | "
                     f"{_median_iqr([metric(r, 'gusty.line_force') for r in rs])} | "
                     f"{_median_iqr([metric(r, 'fig5.completion') for r in rs])} | {fig5_return(rs)} | "
                     f"{_median_iqr([_late_crashes(r['log']) for r in rs])} |")
    lines.append("")
    lines.append("Medians with interquartile ranges across seeds. Robust figure-eights: at least 3 cycles per "
                 "42 s on average and at most 10 % crashes on the 20 held-out gusty traces. Line force over the "
                 "trial: the training fitness's reading, the force along the lines summed over the steps flown "
                 "and divided by the trial's steps (a crash at t of T keeps t / T of the flown mean; the column "
                 "the claims test); over the time flown: the same force averaged over the time flown only, which "
                 "a crash does not lower. Loopers: champions flying more loops than figure-eights (a loop earns "
                 "force too). Fig. 5 return: each champion's median over its flights that reached phase C "
                 "without being parked in phase A (its path within kite_mj.assess.PARKED_SPAN_DEG), then the "
                 "median over the n champions with such a flight; parked: champions all of whose flights were "
                 "parked (left out: staying still is not returning). Training trials crashed: from the run's log, "
                 "the share of its last 20 generations' trials that crashed (how wide the search still is).")
    return lines


# A seed's runs of two conditions draw the same first genomes when these agree (the seed's generator
# then draws them first); they fly the same first generation, the same genomes on the same traces,
# when these agree too (and differ only in how a flight is scored, or in what comes later).
SAME_DRAW = ("optimizer", "cma_protocol", "controller", "centre_crossing", "population", "init_spread")
SAME_TRIALS = SAME_DRAW + ("wind", "start", "trial_seconds", "kite", "mode", "trials_per_tournament", "task")


# Task options that change only how a flight is scored, not what is flown (kite_mj.tasks.pumping).
SCORING_OPTIONS = ("crash_penalty", "crash_cost", "owed_force")


def _flown_options(config: dict) -> dict:
    return {k: v for k, v in config["task_options"].items() if k not in SCORING_OPTIONS}


def pairing(a_runs: list[dict], b_runs: list[dict]) -> str:
    """'trials' (a seed's runs fly the same first generation: tested seed-paired), 'genomes' (the same
    first genomes on other trials: tested as independent, the paired reading shown beside) or ''."""
    from kite_mj.evolve import EvolutionConfig

    # through EvolutionConfig: a run.json older than a setting lacks it, meaning its default
    ca, cb = (EvolutionConfig.from_dict(rs[0]["run"]["config"]).to_dict() for rs in (a_runs, b_runs))
    if all(ca[k] == cb[k] for k in SAME_TRIALS) and _flown_options(ca) == _flown_options(cb):
        return "trials"
    return "genomes" if all(ca[k] == cb[k] for k in SAME_DRAW) else ""


def _direction(a: np.ndarray, b: np.ndarray, name: str, pairs: bool) -> float:
    """Which side the test's own statistic leans to (+1: A larger), not the medians', which tie
    while ranks differ (a sign of 0 then read as 'the opposite holds')."""
    if name == "robust":
        return float(np.sign(((a > b).sum() - (b > a).sum()) if pairs else a.mean() - b.mean()))
    if pairs:  # the signed-rank sum of the pairs that differ
        d = (a - b)[a != b]
        ranks = rankdata(np.abs(d))
        return float(np.sign(ranks[d > 0].sum() - ranks[d < 0].sum()))
    u, _ = mann_whitney(a, b)
    return float(np.sign(u - len(a) * len(b) / 2))


def _test(a: np.ndarray, b: np.ndarray, name: str, pairs: bool) -> tuple[float, str]:
    """(p, the test's name): robust rates by Fisher or McNemar, the rest by Mann-Whitney or Wilcoxon."""
    if name == "robust" and pairs:
        a_only, b_only = int(((a == 1) & (b == 0)).sum()), int(((a == 0) & (b == 1)).sum())
        return mcnemar_exact(a_only, b_only), f"McNemar exact ({a_only} vs {b_only} discordant)"
    if name == "robust":
        ka, kb = int(a.sum()), int(b.sum())
        return fisher_exact(ka, len(a) - ka, kb, len(b) - kb), "Fisher exact"
    if pairs:
        _, p, left = wilcoxon_signed_rank(a, b)
        return p, f"Wilcoxon signed-rank ({left} of {len(a)} pairs differ)"
    return mann_whitney(a, b)[1], "Mann-Whitney U"


def compare(a_runs: list[dict], b_runs: list[dict], name: str, expect: str, rng) -> dict:
    """Effect, interval, p and verdict of condition A against B on one metric: seed-paired when a seed's
    runs fly the same first generation (pairing()), on the seeds both have; independent otherwise."""
    level = pairing(a_runs, b_runs)
    if level:
        by_seed = {r["seed"]: r for r in b_runs}
        a_runs = [r for r in a_runs if r["seed"] in by_seed]
        b_runs = [by_seed[r["seed"]] for r in a_runs]
    pairs = level == "trials"
    a = np.array([metric(r, name) for r in a_runs])
    b = np.array([metric(r, name) for r in b_runs])
    p, test = _test(a, b, name, pairs)
    if name == "robust":
        effect = a.mean() - b.mean()
        if pairs:
            idx = rng.integers(0, len(a), (10000, len(a)))
            lo, hi = np.percentile(a[idx].mean(axis=1) - b[idx].mean(axis=1), [2.5, 97.5])
        else:
            lo, hi = np.percentile(rng.choice(a, (10000, len(a))).mean(axis=1)
                                   - rng.choice(b, (10000, len(b))).mean(axis=1), [2.5, 97.5])
        described = f"{int(a.sum())}/{len(a)} vs {int(b.sum())}/{len(b)}"
    else:
        effect, lo, hi = bootstrap_median_difference(a, b, rng, paired=pairs)
        described = f"median {np.median(a):.4g} vs {np.median(b):.4g}{' N' if name == FORCE else ''}"
        if name == FORCE:
            loops = [np.median([metric(r, "gusty.loops") for r in rs]) for rs in (a_runs, b_runs)]
            described += (f"; loops per 42 s {loops[0]:.2g} vs {loops[1]:.2g}, loopers "
                          f"{sum(map(is_looper, a_runs))} vs {sum(map(is_looper, b_runs))}")
    if level:
        same = sum(ra["champion"]["genome"] == rb["champion"]["genome"] for ra, rb in zip(a_runs, b_runs))
        described += f"; {len(a)} seed pairs, {same} with identical champions"
    if pairs:
        agree = [_generations_alike(ra["log"], rb["log"]) for ra, rb in zip(a_runs, b_runs)]
        described += f", crash counts alike for a median {np.median(agree):.0f} generations"
    if level == "genomes":  # the same first genomes only: the paired reading, for the record
        p_paired, paired_test = _test(a, b, name, True)
        described += f"; seed-paired reading: {paired_test}, p = {p_paired:.3g}"
    expected_sign = 1 if expect == "A" else -1
    direction = _direction(a, b, name, pairs)
    if not np.isfinite(p):
        verdict = "untestable (the paired runs do not differ)"
    elif p < ALPHA and direction == expected_sign:
        verdict = "supported"
    elif p < ALPHA and direction == -expected_sign:
        verdict = "not supported (the opposite holds)"
    elif lo * expected_sign > 0 and hi * expected_sign > 0:
        verdict = "inconclusive (interval excludes 0, test not significant)"
    else:
        verdict = f"inconclusive at n = {len(a)}, {len(b)}"
    return {"described": described, "effect": float(effect), "lo": float(lo), "hi": float(hi), "p": p,
            "test": test, "verdict": verdict}


def _generations_alike(a: list[dict], b: list[dict]) -> int:
    """Generations from the first with the same crash counts in both logs: a proxy for the same
    flights where the fitness values differ by construction (line against total force)."""
    keys = ("crashes", "diverged")
    n = 0
    for ra, rb in zip(a, b):
        if any(ra[k] != rb[k] for k in keys):
            break
        n += 1
    return n


def _first_claim(base: list[dict]) -> list[str]:
    """The paper's first claim, read both ways: some run evolves figure-eights (what the paper shows), and
    most runs do (the stricter reading)."""
    k = sum(r["assessment"]["robust_figure_eights"] for r in base)
    lo, hi = wilson_interval(k, len(base))
    most = "supported" if lo > 0.5 else "not supported" if hi < 0.5 else f"inconclusive at n = {len(base)}"
    exists = f"supported ({k} of {len(base)} runs)" if k else f"not seen in {len(base)} runs"
    return [f"| the GA evolves figure-eight controllers from random in 200 generations x 20: some run does "
            f"(the paper's reading) | dtrnn-line-gusty | robust runs | {k}/{len(base)} | Wilson {lo:.2f}-{hi:.2f} "
            f"| - | - | {exists} |",
            f"| the same, read strictly: most runs do | dtrnn-line-gusty | robust rate above 1/2 | {k}/{len(base)} "
            f"| Wilson {lo:.2f}-{hi:.2f} | - | - | {most} |"]


def _tested(rows, runs) -> list[tuple]:
    return [(claim, a, b, name, expect) for claim, a, b, name, expect in rows
            if len(runs.get(a, [])) >= MIN_RUNS and len(runs.get(b, [])) >= MIN_RUNS]


def claim_table(runs: dict[str, list[dict]], continuations: dict[str, str], rng) -> list[str]:
    """The paper's claims, then the questions beyond the paper; Holm over every test of both."""
    header = ["| claim | A vs B | metric | measured (A vs B) | effect A - B (95 % bootstrap) | test, p | Holm p | "
              "verdict |", "|---|---|---|---|---|---|---|---|"]
    paper, beyond = _tested(CLAIMS, runs), _tested(BEYOND, runs)
    results = [compare(runs[a], runs[b], name, expect, rng) for _, a, b, name, expect in paper + beyond]
    finite = [c["p"] for c in results if np.isfinite(c["p"])]
    adjusted = iter(holm(finite))
    holm_p = [next(adjusted) if np.isfinite(c["p"]) else math.nan for c in results]
    family = len(finite)

    def row(claim, a, b, name, c, p_holm):
        verdict = c["verdict"]
        if verdict in ("supported", "not supported (the opposite holds)") and not p_holm < ALPHA:
            verdict = verdict.replace(" (the opposite holds)", ": the opposite holds") + \
                f" (not after Holm's correction for the {family} tests)"
        return (f"| {claim} | {a} vs {b} | {name} | {c['described']} | {c['effect']:+.3g} "
                f"({c['lo']:+.3g}..{c['hi']:+.3g}) | {c['test']}, {c['p']:.3g} | {p_holm:.3g} | {verdict} |")

    rows = [row(claim, a, b, name, c, ph) for (claim, a, b, name, _), c, ph in zip(paper + beyond, results, holm_p)]
    lines = ["### The paper's claims", "", *header]
    if runs.get("dtrnn-line-gusty"):
        lines += _first_claim(runs["dtrnn-line-gusty"])
    lines += rows[:len(paper)]
    lines += ["", "### Beyond the paper", "", "Questions the paper does not ask: the same tests, in the same "
              "Holm family.", "", *header, *rows[len(paper):]]
    for name, source in continuations.items():
        src = {r["seed"]: r for r in runs.get(source, [])}
        pairs = [(src[r["seed"]], r) for r in runs.get(name, []) if r["seed"] in src]
        if not pairs:
            continue
        n_src, gens = len(pairs[0][0]["log"]), len(pairs[0][1]["log"])
        before = [_window_mean(s["log"], n_src) for s, _ in pairs]
        after = [_window_mean(r["log"], gens) for _, r in pairs]
        rising = sum(e > s for s, e in zip(before, after))
        lines.append(f"| fitness \"keeps rising\" after {n_src} generations | {name} ({gens} generations) vs "
                     f"{source} ({n_src}), same seeds | population mean fitness, last 20 generations | "
                     f"{', '.join(f'{s:.0f} -> {e:.0f}' for s, e in zip(before, after))} N | "
                     f"rose in {rising} of {len(pairs)} | - | - | inconclusive at n = {len(pairs)} (descriptive) |")
        # the same question of the champions, on the held-out test set
        force = [(metric(s, FORCE), metric(r, FORCE)) for s, r in pairs]
        robust = [(metric(s, "robust"), metric(r, "robust")) for s, r in pairs]
        lines.append(f"| the champion keeps improving after {n_src} generations | {name} vs {source}, same seeds | "
                     f"champion line force over the trial on the gusty test set; robust figure-eights | "
                     f"{', '.join(f'{a:.0f} -> {b:.0f}' for a, b in force)} N; robust "
                     f"{int(sum(a for a, _ in robust))} -> {int(sum(b for _, b in robust))} of {len(pairs)} | "
                     f"force rose in {sum(b > a for a, b in force)} of {len(pairs)} | - | - | "
                     f"inconclusive at n = {len(pairs)} (descriptive) |")
    listed = [f"{n} ({len(runs[n])} run)" for n in {x for row in CLAIMS + BEYOND for x in row[1:3]}
              if 0 < len(runs.get(n, [])) < MIN_RUNS]
    lines.append("")
    if listed:
        lines += [f"Not tested yet (fewer than {MIN_RUNS} finished runs): {', '.join(sorted(listed))}.", ""]
    lines.append(f"Verdicts: supported when the test gives p < {ALPHA} and its statistic leans the way the claim "
                 "states; not supported when it is significant the other way; otherwise inconclusive at this n. "
                 "Force is the line force over the whole trial, zero after a crash (as in training). "
                 "Seed-paired tests (Wilcoxon signed-rank, McNemar) where the two conditions' runs of a seed fly "
                 "the same first generation, the same genomes on the same traces (report.SAME_TRIALS), and differ "
                 "only in how a flight is scored; Mann-Whitney U and Fisher's exact test otherwise. Where a seed's "
                 "runs draw the same first genomes but fly them on other wind, the paired reading is shown beside "
                 "(not in the Holm family): its pairs share only a start. Effects are differences of medians (rates for "
                 "robust figure-eights) with percentile bootstrap intervals over seeds (over seed pairs when "
                 f"paired). Holm p: each p adjusted for all {family} tests of both tables (Holm 1979), which keeps "
                 f"the chance of any false verdict either way below {ALPHA}; a verdict reached only before the correction is marked so.")
    return lines


def _window_mean(log: list[dict], end: int, width: int = 20) -> float:
    rows = [r["mean"] for r in log[max(0, end - width):end]]
    return float(np.mean(rows)) if rows else math.nan


def plot_curves(runs: dict[str, list[dict]], out: pathlib.Path) -> pathlib.Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 5))
    for k, (name, rs) in enumerate(runs.items()):
        n = min(len(r["log"]) for r in rs)
        m = np.array([[row["mean"] for row in r["log"][:n]] for r in rs])
        gen = np.arange(1, n + 1)
        q1, med, q3 = np.percentile(m, [25, 50, 75], axis=0)
        ax.plot(gen, med, c=f"C{k}", label=f"{name} (n = {len(rs)})")
        ax.fill_between(gen, q1, q3, color=f"C{k}", alpha=0.2)
    ax.set(xlabel="generation", ylabel="population mean trial fitness (N)",
           title="Fitness per generation: median across seeds, interquartile band")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def paper_figures(best: dict, root: pathlib.Path, suffix: str = "", polar: bool = True):
    """Figs. 3-5 from a champion: the polar (polar=True), a 42 s gusty flight, the fig5 wind's phases;
    file names end in `suffix`. Returns the paths and a note on how each flight ended."""
    from kite_mj.controllers import NetworkPolicy, load_controller
    from kite_mj.geometry import kite_geometry
    from kite_mj.kite import Kite
    from kite_mj.plots import plot_flight, plot_phases, plot_polar
    from kite_mj.rollout import fly
    from kite_mj.wind import parse_wind

    kite = Kite.build(kite_geometry(best["run"]["config"].get("kite", "default")))
    spec, genome, _ = load_controller(best["dir"] / rundir.CHAMPION)
    out, notes = ([plot_polar([kite.polar], root / "fig3_polar.png")] if polar else []), []
    for wind, seconds, name in (("gusty", 42.0, "fig4_flight"), ("fig5", 120.0, "fig5_flight")):
        steps = to_steps(seconds, kite.timestep)
        record = fly(kite, NetworkPolicy(spec, genome[None], kite.timestep),
                     parse_wind(wind).trace(steps, kite.timestep, 1)[None], [1], record=True).record
        ended = record["crash_time"][0]
        notes.append(f"{wind} {seconds:g} s: " + ("flown to the end" if not np.isfinite(ended) else
                                                   f"{'diverged' if record['diverged'][0] else 'crashed'} "
                                                   f"at {ended:.1f} s"))
        if wind == "gusty":
            out.append(plot_flight(record, root / f"{name}{suffix}.png"))
        else:
            out.append(plot_phases(record, root / f"{name}{suffix}.png", 40.0))
    return out, notes


def unique_wall_seconds(runs: dict[str, list[dict]]) -> float:
    """Generations' wall time over all runs, each generation once: a continuation's log begins with
    its source's rows, copied (kite_mj.grid), which the source already counts."""
    total = 0.0
    for rs in runs.values():
        for r in rs:
            copied = 0
            if r["source"] is not None:
                src = [s for s in runs.get(r["source"], []) if s["seed"] == r["seed"]]
                copied = len(src[0]["log"]) if src else 0
            total += sum(row["wall_seconds"] for row in r["log"][copied:])
    return total


def per_seed_table(runs: dict[str, list[dict]], names: tuple[str, ...]) -> list[str]:
    """Seed by seed: each condition's champion force over the trial (R: robust figure-eights; CMA-ES's
    fair protocol: mean or sample, the candidate the champion was)."""
    names = tuple(n for n in names if runs.get(n))
    seeds = sorted({r["seed"] for n in names for r in runs[n]})
    lines = ["| seed | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    for seed in seeds:
        cells = []
        for n in names:
            r = [x for x in runs[n] if x["seed"] == seed]
            if not r:
                cells.append("-")
                continue
            r = r[0]
            kind = r["champion"]["champion"].get("candidate")
            cells.append(f"{metric(r, FORCE):.0f}{' R' if r['assessment']['robust_figure_eights'] else ''}"
                         + (f" ({kind})" if kind and r["run"]["config"].get("cma_protocol") == "fair" else ""))
        lines.append(f"| {seed} | " + " | ".join(cells) + " |")
    lines += ["", "Champion line force over the trial on the gusty test set, N; R: robust figure-eights."]
    return lines


def write_report(root: pathlib.Path, figures: bool = True) -> pathlib.Path:
    root = pathlib.Path(root)
    if not (root / GRID_FILE).exists():
        raise ValueError(f"{root} is not a grid directory (no {GRID_FILE})")
    runs = load_runs(root)
    if not runs:
        raise ValueError(f"{root}: no finished, assessed runs yet")
    grid = Grid.load(root / GRID_FILE)
    continuations = {name: c["from"] for name, c in grid.data.get("continuations", {}).items()}
    total = len(grid.cells())
    done = sum(len(v) for v in runs.values())
    wall = unique_wall_seconds(runs)
    hashes = sorted({r["run"]["model_hash"] for rs in runs.values() for r in rs})
    model_line = (f"All runs flew one model (hash {hashes[0][:12]}...)." if len(hashes) == 1 else
                  f"WARNING: the runs flew {len(hashes)} different models ({', '.join(h[:12] for h in hashes)}); "
                  "comparisons across them mix models.")
    rng = np.random.default_rng(0)  # the bootstrap's; fixed so the report is reproducible
    unfinished = [f"{name} {sum(c.name == name for c in grid.cells()) - len(runs.get(name, []))}"
                  for name in dict.fromkeys(c.name for c in grid.cells())
                  if len(runs.get(name, [])) < sum(c.name == name for c in grid.cells())]
    lines = [f"# Report: {root.name}", "",
             f"Reproduce: `kite-mj grid {root / GRID_FILE} --out {root} && kite-mj report {root}`", "",
             f"{done} of {total} runs finished and assessed"
             + (f" (still to run: {', '.join(unfinished)})" if unfinished else "")
             + f". Generations' wall time, summed over runs, each generation once: {wall / 3600:.1f} h (each "
             f"run's own seconds; runs shared the machine's cores). {model_line}", "",
             "## Conditions", "", *condition_table(runs), "", "## Claims", "",
             *claim_table(runs, continuations, rng), ""]
    cmaes = ("dtrnn-line-gusty", "cmaes-dtrnn-line-gusty", "cmaes-fair-dtrnn-line-gusty")
    if sum(bool(runs.get(n)) for n in cmaes) > 1:
        lines += ["## The GA and CMA-ES, seed by seed", "", *per_seed_table(runs, cmaes), ""]
    lines += ["## Figures", "", "![fitness](fitness_curves.png)", ""]
    plot_curves(runs, root / "fitness_curves.png")
    if figures:
        def rank(r):
            return (r["assessment"]["robust_figure_eights"], metric(r, FORCE))

        def about(r):
            return (f"{r['dir'].relative_to(root)}: robust {'yes' if r['assessment']['robust_figure_eights'] else 'no'}"
                    f", {metric(r, FORCE):.0f} N over the trial on the gusty test set")

        paper_budget = [r for rs in runs.values() for r in rs if r["source"] is None]
        best = max(paper_budget, key=rank)
        paths, notes = paper_figures(best, root)
        lines += [f"Figs. 3-5 from the best champion of the paper's budget ({about(best)}), flown on wind seed 1 "
                  f"({'; '.join(notes)}):", ""]
        lines += [f"![{p.stem}]({p.name})" for p in paths]
        longer = [r for rs in runs.values() for r in rs if r["source"] is not None]
        if longer:
            best = max(longer, key=rank)
            paths, notes = paper_figures(best, root, suffix="_continued", polar=False)
            lines += ["", f"The best continued champion ({about(best)}), the same flights "
                      f"({'; '.join(notes)}):", ""]
            lines += [f"![{p.stem}]({p.name})" for p in paths]
    out = root / "REPORT.md"
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return out
