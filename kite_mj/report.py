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

from kite_mj.grid import Grid, GRID_FILE
from kite_mj.stats import bootstrap_median_difference, fisher_exact, holm, mann_whitney, wilson_interval

# (claim in the paper's words, condition A, condition B, metric, which side the paper expects to be larger)
CLAIMS = (
    ("the DTRNN \"found the best solutions\" (section 3)", "dtrnn-line-gusty", "ctrnn-line-gusty",
     "gusty.line_force", "A"),
    ("the DTRNN \"found the best solutions\": robust figure-eights", "dtrnn-line-gusty", "ctrnn-line-gusty",
     "robust", "A"),
    ("starting CTRNNs at the centre-crossing condition helps them (the paper's guess why CTRNN lost)",
     "ctrnn-cc-line-gusty", "ctrnn-line-gusty", "gusty.line_force", "A"),
    ("line-force fitness gives \"significantly more figure repetitions\" than total force",
     "dtrnn-line-gusty", "dtrnn-total-gusty", "gusty.cycles_per_42s", "A"),
    ("controllers evolved in constant wind \"crashed in slight gusts\"", "dtrnn-line-constant",
     "dtrnn-line-gusty", "light.crash_rate", "A"),
    ("gust training matters: robust figure-eights", "dtrnn-line-gusty", "dtrnn-line-constant", "robust", "A"),
    ("the microbial GA is a good choice (vs CMA-ES, same budget): champion force", "dtrnn-line-gusty",
     "cmaes-dtrnn-line-gusty", "gusty.line_force", "A"),
    ("the microbial GA is a good choice (vs CMA-ES): robust figure-eights", "dtrnn-line-gusty",
     "cmaes-dtrnn-line-gusty", "robust", "A"),
)
ALPHA = 0.05


def load_runs(root: pathlib.Path) -> dict[str, list[dict]]:
    """Condition (or continuation) -> its finished runs, in seed order."""
    grid = Grid.load(pathlib.Path(root) / GRID_FILE)
    runs: dict[str, list[dict]] = {}
    for cell in grid.cells():
        d = cell.directory(root)
        if not (d / "assessment.json").exists():
            continue
        if cell.config.get("task", "figure8") != "figure8":
            raise ValueError(f"{d} is a {cell.config['task']} run: kite-mj report covers figure-eight grids "
                             "(for pumping runs: scripts/pumping_report.py)")
        with open(d / "log.csv", newline="", encoding="utf-8") as f:
            log = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
        runs.setdefault(cell.name, []).append({
            "seed": cell.seed, "dir": d, "log": log,
            "champion": json.loads((d / "champion.json").read_text(encoding="utf-8")),
            "assessment": json.loads((d / "assessment.json").read_text(encoding="utf-8")),
            "run": json.loads((d / "run.json").read_text(encoding="utf-8")),
        })
    return runs


def metric(run: dict, name: str) -> float:
    if name == "robust":
        return float(run["assessment"]["robust_figure_eights"])
    wind, key = name.split(".")
    return float(run["assessment"][wind][key])


def _median_iqr(values) -> str:
    v = np.asarray([x for x in values if np.isfinite(x)], float)
    if not len(v):
        return "-"
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return f"{med:.2f} ({q1:.2f}-{q3:.2f})" if abs(med) < 10 else f"{med:.0f} ({q1:.0f}-{q3:.0f})"


def condition_table(runs: dict[str, list[dict]]) -> list[str]:
    lines = ["| condition | runs | robust figure-eights (95 % Wilson) | crash rate gusty / light / storm | "
             "cycles per 42 s (gusty) | line force, N (gusty) | fig5 completion | fig5 return (deg) |",
             "|---|---|---|---|---|---|---|---|"]
    for name, rs in runs.items():
        k = sum(r["assessment"]["robust_figure_eights"] for r in rs)
        lo, hi = wilson_interval(k, len(rs))
        crash = " / ".join(_median_iqr([metric(r, f"{w}.crash_rate") for r in rs]) for w in ("gusty", "light", "storm"))
        lines.append(f"| {name} | {len(rs)} | {k}/{len(rs)} ({lo:.2f}-{hi:.2f}) | {crash} | "
                     f"{_median_iqr([metric(r, 'gusty.cycles_per_42s') for r in rs])} | "
                     f"{_median_iqr([metric(r, 'gusty.line_force') for r in rs])} | "
                     f"{_median_iqr([metric(r, 'fig5.completion') for r in rs])} | "
                     f"{_median_iqr([metric(r, 'fig5.return_deg') for r in rs])} |")
    lines.append("")
    lines.append("Medians with interquartile ranges across seeds. Robust figure-eights: at least 3 cycles per "
                 "42 s on average and at most 10 % crashes on the 20 held-out gusty traces.")
    return lines


def compare(a_runs: list[dict], b_runs: list[dict], name: str, expect: str, rng) -> dict:
    """Effect, interval, p and verdict of condition A against B on one metric."""
    a = np.array([metric(r, name) for r in a_runs])
    b = np.array([metric(r, name) for r in b_runs])
    if name == "robust":
        ka, kb = int(a.sum()), int(b.sum())
        effect = ka / len(a) - kb / len(b)
        ra = rng.choice(a, (10000, len(a))).mean(axis=1)
        rb = rng.choice(b, (10000, len(b))).mean(axis=1)
        lo, hi = np.percentile(ra - rb, [2.5, 97.5])
        p = fisher_exact(ka, len(a) - ka, kb, len(b) - kb)
        test = "Fisher exact"
        described = f"{ka}/{len(a)} vs {kb}/{len(b)}"
    else:
        effect, lo, hi = bootstrap_median_difference(a, b, rng)
        p = mann_whitney(a, b)[1]
        test = "Mann-Whitney U"
        described = f"median {np.median(a):.4g} vs {np.median(b):.4g}"
    expected_sign = 1 if expect == "A" else -1
    if p < ALPHA and np.sign(effect) == expected_sign:
        verdict = "supported"
    elif p < ALPHA:
        verdict = "not supported (the opposite holds)"
    elif lo * expected_sign > 0:
        verdict = "inconclusive (interval excludes 0, test not significant)"
    else:
        verdict = f"inconclusive at n = {len(a)}, {len(b)}"
    return {"described": described, "effect": effect, "lo": float(lo), "hi": float(hi), "p": p, "test": test,
            "verdict": verdict}


def claim_table(runs: dict[str, list[dict]], continuations: dict[str, str], rng) -> list[str]:
    lines = ["| claim | A vs B | metric | measured (A vs B) | effect A - B (95 % bootstrap) | test, p | Holm p | verdict |",
             "|---|---|---|---|---|---|---|---|"]
    base = runs.get("dtrnn-line-gusty")
    if base:
        k = sum(r["assessment"]["robust_figure_eights"] for r in base)
        lo, hi = wilson_interval(k, len(base))
        verdict = ("supported" if lo > 0.5 else "not supported" if hi < 0.5 else f"inconclusive at n = {len(base)}")
        lines.append(f"| the GA evolves figure-eight controllers from random in 200 generations x 20 (most runs) | "
                     f"dtrnn-line-gusty | robust rate | {k}/{len(base)} | Wilson {lo:.2f}-{hi:.2f} | - | - | {verdict} |")
    tested = [(claim, a, b, name, compare(runs[a], runs[b], name, expect, rng))
              for claim, a, b, name, expect in CLAIMS if a in runs and b in runs]
    for (claim, a, b, name, c), p_holm in zip(tested, holm([t[-1]["p"] for t in tested])):
        verdict = c["verdict"]
        if verdict == "supported" and not p_holm < ALPHA:
            verdict = f"supported (not after Holm's correction for the {len(tested)} tests)"
        lines.append(f"| {claim} | {a} vs {b} | {name} | {c['described']} | {c['effect']:+.3g} "
                     f"({c['lo']:+.3g}..{c['hi']:+.3g}) | {c['test']}, {c['p']:.3g} | {p_holm:.3g} | {verdict} |")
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
        force = [(metric(s, "gusty.line_force"), metric(r, "gusty.line_force")) for s, r in pairs]
        robust = [(metric(s, "robust"), metric(r, "robust")) for s, r in pairs]
        lines.append(f"| the champion keeps improving after {n_src} generations | {name} vs {source}, same seeds | "
                     f"champion line force on the gusty test set; robust figure-eights | "
                     f"{', '.join(f'{a:.0f} -> {b:.0f}' for a, b in force)} N; robust "
                     f"{int(sum(a for a, _ in robust))} -> {int(sum(b for _, b in robust))} of {len(pairs)} | "
                     f"force rose in {sum(b > a for a, b in force)} of {len(pairs)} | - | - | "
                     f"inconclusive at n = {len(pairs)} (descriptive) |")
    lines.append("")
    lines.append(f"Verdicts: supported when the test gives p < {ALPHA} in the direction the paper states; "
                 "not supported when it is significant the other way; otherwise inconclusive at this n. "
                 "Effects are differences of medians (rates for robust figure-eights) with percentile "
                 "bootstrap intervals over seeds. Holm p: the test's p adjusted for all the table's tests "
                 "(Holm 1979), which keeps the chance of any false 'supported' in the table below "
                 f"{ALPHA}; a claim supported only before it is marked so.")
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


def paper_figures(best: dict, root: pathlib.Path) -> list[pathlib.Path]:
    """Figs. 3-5 from the best champion: its polar, a 42 s gusty flight, the fig5 wind's phases."""
    from kite_mj.controllers import NetworkPolicy, load_controller
    from kite_mj.geometry import kite_geometry
    from kite_mj.kite import Kite
    from kite_mj.plots import plot_flight, plot_phases, plot_polar
    from kite_mj.rollout import fly
    from kite_mj.wind import parse_wind

    kite = Kite.build(kite_geometry(best["run"]["config"].get("kite", "default")))
    spec, genome, _ = load_controller(best["dir"] / "champion.json")
    out, notes = [plot_polar([kite.polar], root / "fig3_polar.png")], []
    for wind, seconds, name in (("gusty", 42.0, "fig4_flight.png"), ("fig5", 120.0, "fig5_flight.png")):
        steps = int(round(seconds / kite.timestep))
        record = fly(kite, NetworkPolicy(spec, genome[None], kite.timestep),
                     parse_wind(wind).trace(steps, kite.timestep, 1)[None], [1], record=True).record
        ended = record["crash_time"][0]
        notes.append(f"{wind} {seconds:g} s: " + ("flown to the end" if not np.isfinite(ended) else
                                                   f"{'diverged' if record['diverged'][0] else 'crashed'} "
                                                   f"at {ended:.1f} s"))
        if wind == "gusty":
            out.append(plot_flight(record, root / name))
        else:
            out.append(plot_phases(record, root / name, 40.0))
    return out, notes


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
    wall = sum(row["wall_seconds"] for rs in runs.values() for r in rs for row in r["log"])
    hashes = sorted({r["run"]["model_hash"] for rs in runs.values() for r in rs})
    model_line = (f"All runs flew one model (hash {hashes[0][:12]}...)." if len(hashes) == 1 else
                  f"WARNING: the runs flew {len(hashes)} different models ({', '.join(h[:12] for h in hashes)}); "
                  "comparisons across them mix models.")
    rng = np.random.default_rng(0)  # the bootstrap's; fixed so the report is reproducible
    lines = [f"# Report: {root.name}", "",
             f"Reproduce: `kite-mj grid {root / GRID_FILE} --out {root} && kite-mj report {root}`", "",
             f"{done} of {total} runs finished and assessed. Generations' wall time, summed over runs: "
             f"{wall / 3600:.1f} h (each run's own seconds; runs shared the machine's cores). {model_line}", "",
             "## Conditions", "", *condition_table(runs), "", "## The paper's claims", "", *claim_table(runs, continuations, rng), "",
             "## Figures", "", "![fitness](fitness_curves.png)", ""]
    plot_curves(runs, root / "fitness_curves.png")
    if figures:
        candidates = [r for rs in runs.values() for r in rs]
        best = max(candidates, key=lambda r: (r["assessment"]["robust_figure_eights"], metric(r, "gusty.line_force")))
        paths, notes = paper_figures(best, root)
        lines += [f"Figs. 3-5 from the best champion ({best['dir'].relative_to(root)}: robust "
                  f"{'yes' if best['assessment']['robust_figure_eights'] else 'no'}, "
                  f"{metric(best, 'gusty.line_force'):.0f} N on the gusty test set), flown on wind seed 1 "
                  f"({'; '.join(notes)}):", ""]
        lines += [f"![{p.stem}]({p.name})" for p in paths]
    out = root / "REPORT.md"
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return out
