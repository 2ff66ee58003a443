"""Pumping-cycle power from flight records: cycles, energy, duty cycle, Loyd fraction.

A cycle runs from the start of one traction phase to the start of the next
(traction, then retraction); the first traction phase starts at launch with
the kite at zenith and is not counted as a whole cycle. Powers are ground
mechanical powers (W, kite_mj.tasks.pumping): positive while reeling out.

  net power       energy over the whole trial / trial time
  cycle power     energy at the end of the last whole cycle (the last return
                  to L_min, the launch cycle included) / trial time: the
                  fitness's basis; line paid out and not reeled back is owed
  traction power  mean power while reeling out in traction phases
  reel-out factor mean reel-out speed / wind speed in traction, time-weighted
  Loyd fraction   traction power / Loyd's limit of the whole kite with its
                  lines' drag (kite_mj.references) at the wind of those phases
                  (P_Loyd scales with v^3: the mean of v^3 there is used) and
                  their mean line length
  duty cycle      traction time / cycle time, over whole cycles
  ideal cycle     the ideal pumping cycle's power (kite_mj.references: Luchsinger
                  2013) of the whole kite at this flight's wind (the cube
                  root of the mean v^3 over the steps flown), reeling in a
                  kite of no lift; and, where the kite's depower floor is
                  measured, the same with that floor (its L/D bounds the
                  reel-in on the window's downwind side; the floor measured at
                  8 m/s, taken at every wind, though it falls as the wind rises)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from kite_mj.references import PowerReference


PUMPING_KEYS = ("line_length", "reel_speed", "phase", "power", "winch_tension")


def is_pumping_record(record: dict) -> bool:
    return all(key in record for key in PUMPING_KEYS)


@dataclasses.dataclass(frozen=True)
class PowerAnalysis:
    seconds: float  # trial length asked for
    seconds_flown: float
    crashed: bool
    diverged: bool
    net_power: float  # W over the whole trial
    cycle_power: float  # W: the energy of the whole cycles over the trial time
    traction_power: float  # W
    retraction_power: float  # W (negative: the winch drives)
    cycles: int  # whole cycles
    cycle_time: float  # s, mean over whole cycles (NaN if none)
    energy_per_cycle: float  # J, mean over whole cycles (NaN if none)
    duty_cycle: float
    reel_out_factor: float
    loyd_power: float  # W, the whole kite's with its lines' drag, at this flight's traction wind and length
    loyd_fraction: float
    ideal_cycle_power: float  # W, the ideal pumping cycle's at this flight's wind
    own_depower_cycle_power: float  # W, the same with the kite's own depower floor (NaN: not measured)
    peak_tension: float  # N, total of the four lines

    def lines(self) -> list[str]:
        end = ("crashed" if self.crashed else "diverged" if self.diverged else "flew to the end")
        return [
            f"flight              {self.seconds_flown:.1f} of {self.seconds:.0f} s, {end}",
            f"net power           {self.net_power:.0f} W (mean over the trial)",
            f"whole-cycle power   {self.cycle_power:.0f} W: the energy up to the last return to the shortest line, "
            "launch cycle included, over the trial",
            f"traction power      {self.traction_power:.0f} W = {100 * self.loyd_fraction:.0f} % of Loyd's limit "
            f"({self.loyd_power:.0f} W: the whole kite with its lines' drag, at this traction's wind)",
            f"retraction power    {self.retraction_power:.0f} W",
            (f"cycles              {self.cycles} after the launch cycle, {self.cycle_time:.1f} s and "
             f"{self.energy_per_cycle / 1e3:.2f} kJ each (mean)" if self.cycles else
             "cycles              none after the launch cycle (which counts in the power above, not here: "
             "it starts at zenith, not at the shortest line)"),
            f"duty cycle          {self.duty_cycle:.2f} (traction time / cycle time)" if self.cycles else
            "duty cycle          - (no cycle after the launch cycle)",
            f"reel-out factor     {self.reel_out_factor:.2f} (Loyd's optimum 1/3)",
            f"ideal cycle         {self.ideal_cycle_power:.0f} W at this flight's wind (Luchsinger 2013, the whole "
            f"kite, reeled in with no lift): whole cycles here are {100 * self.cycle_power / self.ideal_cycle_power:.0f} "
            "% of it",
            *([] if math.isnan(self.own_depower_cycle_power) else [
                f"                    {self.own_depower_cycle_power:.0f} W with this kite's own depower (its lift "
                f"bounds the reel-in on the window's downwind side): whole cycles are "
                f"{100 * self.cycle_power / self.own_depower_cycle_power:.0f} % of it"]),
            f"peak line tension   {self.peak_tension:.0f} N (four lines)",
        ]


def analyze_power(record: dict, kite_index: int, reference) -> PowerAnalysis:
    """The module docstring's numbers for kite `kite_index` of a pumping record; reference: the kite's
    kite_mj.references.PowerReference."""
    if not is_pumping_record(record):
        raise ValueError("not a pumping flight record (no winch fields): fly it with the pumping task")
    dt = float(record["timestep"])
    i = kite_index
    flying = record["flying"][:, i]
    steps = int(flying.sum())
    power = record["power"][:steps, i]
    phase = record["phase"][:steps, i]
    speed = record["reel_speed"][:steps, i]
    wind = np.linalg.norm(record["wind"][:steps, i, :2], axis=1)
    n_steps = int(record.get("steps_asked", len(record["time"])))  # older records: as long as flown
    traction = phase == 0.0
    reeling = traction & (speed > 0)
    starts = np.flatnonzero(np.diff(phase) < 0) + 1  # retraction -> traction
    banked = float(power[:starts[-1] + 1].sum() * dt) if len(starts) else 0.0
    cycle_energy = [power[a:b].sum() * dt for a, b in zip(starts[:-1], starts[1:])]
    cycle_time = [(b - a) * dt for a, b in zip(starts[:-1], starts[1:])]
    duty = [np.mean(traction[a:b]) for a, b in zip(starts[:-1], starts[1:])]
    v3 = float(np.mean(wind[reeling] ** 3)) if reeling.any() else float("nan")
    length = float(record["line_length"][:steps, i][reeling].mean()) if reeling.any() else 0.0
    loyd = reference.loyd(1.0, length)["power_W"] * v3
    traction_power = float(power[reeling].mean()) if reeling.any() else 0.0
    cycle_wind = float(np.mean(wind ** 3)) ** (1 / 3) if steps else math.nan
    own = reference.own_depower_cycle(cycle_wind) if steps else None
    return PowerAnalysis(
        seconds=n_steps * dt, seconds_flown=steps * dt,
        crashed=bool(record["crashed"][i]), diverged=bool(record["diverged"][i]),
        net_power=float(power.sum() * dt / (n_steps * dt)),
        cycle_power=banked / (n_steps * dt),
        traction_power=traction_power,
        retraction_power=float(power[~traction].mean()) if (~traction).any() else 0.0,
        cycles=len(cycle_energy),
        cycle_time=float(np.mean(cycle_time)) if cycle_time else math.nan,
        energy_per_cycle=float(np.mean(cycle_energy)) if cycle_energy else math.nan,
        duty_cycle=float(np.mean(duty)) if duty else math.nan,
        reel_out_factor=float(speed[reeling].mean() / wind[reeling].mean()) if reeling.any() else 0.0,
        loyd_power=loyd, loyd_fraction=traction_power / loyd if loyd > 0 else math.nan,
        ideal_cycle_power=reference.ideal_cycle(cycle_wind)["cycle_power_W"] if steps else math.nan,
        own_depower_cycle_power=own["cycle_power_W"] if steps and own else math.nan,
        peak_tension=float(record["winch_tension"][:steps, i].max()) if steps else 0.0,
    )


def succeeded(flight) -> bool:
    """The issue's bar, flight by flight (a PowerAnalysis or its dict): power
    of whole cycles > 0 (so at least one cycle) and no crash or divergence.
    PumpingTask.champion_success is the same test on a batch's arrays."""
    f = flight if isinstance(flight, dict) else dataclasses.asdict(flight)
    return bool(f["cycle_power"] > 0 and not (f["crashed"] or f["diverged"]))


def assess_policy(kite, make_policy, task, wind, traces: int = 20, seconds: float | None = None,
                  first_seed: int = 10**9, progress=None, qpos0=None) -> tuple[dict, dict]:
    """A pumping policy for n kites, make_policy(n), on `traces` fresh traces
    in one batch: per-flight PowerAnalysis fields and their summary
    (JSON-able), and the flight record. 'positive_without_crash': every
    flight succeeded(). qpos0: the start pose (rollout.start_positions);
    None: the kite's own, at the zenith."""
    from kite_mj.rollout import fly
    from kite_mj.sim import steps as to_steps

    seconds = task.default_seconds if seconds is None else seconds
    if traces < 1:
        raise ValueError(f"need traces >= 1, got {traces}")
    seeds = first_seed + np.arange(traces)
    steps = to_steps(seconds, kite.timestep)
    flight = fly(kite, make_policy(traces), wind.traces(steps, kite.timestep, seeds), seeds, record=True,
                 task=task, progress=progress, qpos0=qpos0)
    reference = PowerReference.of(kite, task.config)
    flights = [analyze_power(flight.record, i, reference) for i in range(traces)]
    failed = [f.crashed or f.diverged for f in flights]
    ledger = flight.ledger  # kept with the record (kite_mj.energy)

    def median(field):
        values = [getattr(f, field) for f in flights if math.isfinite(getattr(f, field))]
        return float(np.median(values)) if values else math.nan

    return {
        "wind": wind.name, "traces": traces, "seconds": seconds, "first_seed": first_seed,
        "model_hash": kite.model_hash, "task_config": task.config.to_dict(),
        "crash_rate": float(np.mean(failed)),
        "positive_without_crash": all(succeeded(f) for f in flights),
        "net_power_mean": float(np.mean([f.net_power for f in flights])),
        "net_power_min": float(np.min([f.net_power for f in flights])),
        "cycle_power_mean": float(np.mean([f.cycle_power for f in flights])),
        "cycle_power_min": float(np.min([f.cycle_power for f in flights])),
        "traction_power": median("traction_power"), "loyd_fraction": median("loyd_fraction"),
        "cycle_time": median("cycle_time"), "energy_per_cycle": median("energy_per_cycle"),
        "duty_cycle": median("duty_cycle"), "reel_out_factor": median("reel_out_factor"),
        "cycles": float(np.mean([f.cycles for f in flights])),
        # the energy ledger: the largest |residual| over the flights as a fraction of its largest term
        # (positive: energy the model made), and the ground's net energy less the actuators' work, as power
        "ledger_residual_fraction_max": float(ledger["residual_fraction"][np.argmax(np.abs(ledger["residual_fraction"]))]),
        "ledger_net_power_mean": float(np.mean(ledger["net_energy"]) / seconds),
        "flights": [dataclasses.asdict(f) for f in flights],
    }, flight.record


def assess_pumping(kite, spec, genome, task, wind, traces: int = 20, seconds: float | None = None,
                   first_seed: int = 10**9, progress=None, qpos0=None) -> dict:
    """assess_policy's summary for one network controller (spec, genome), from qpos0 (None: the zenith)."""
    from kite_mj.controllers import NetworkPolicy

    def make_policy(n):
        return NetworkPolicy.copies(spec, genome, n, kite.timestep, task.input_scale)

    return assess_policy(kite, make_policy, task, wind, traces, seconds, first_seed, progress, qpos0)[0]


def assessment_lines(result: dict) -> list[str]:
    return [
        f"flights             {result['traces']} x {result['seconds']:g} s, wind {result['wind']}",
        f"crash rate          {result['crash_rate']:.2f}",
        f"net power           {result['net_power_mean']:.0f} W mean, {result['net_power_min']:.0f} W worst flight",
        f"whole cycles' power {result['cycle_power_mean']:.0f} W mean, {result['cycle_power_min']:.0f} W worst",
        f"positive, no crash  {'yes' if result['positive_without_crash'] else 'no'} (every flight)",
        f"traction power      {result['traction_power']:.0f} W = {100 * result['loyd_fraction']:.0f} % of Loyd "
        "(medians)",
        f"cycles              {result['cycles']:.1f} per flight, {result['cycle_time']:.1f} s, "
        f"{result['energy_per_cycle'] / 1e3:.2f} kJ each (medians)",
        f"duty cycle          {result['duty_cycle']:.2f}; reel-out factor {result['reel_out_factor']:.2f}",
    ] + ([f"energy ledger       net power after the actuators' work {result['ledger_net_power_mean']:.0f} W mean; "
          f"worst residual {100 * result['ledger_residual_fraction_max']:+.1f} % of the largest term"]
         if "ledger_net_power_mean" in result else [])


def power_curve(kite, task, make_policy, speeds=(6, 7, 8, 9, 10, 11, 12), traces: int = 5,
                seconds: float | None = None, first_seed: int = 3 * 10**9) -> list[dict]:
    """Net power against base wind speed: the gusty preset's gusts around each
    speed, `traces` fresh traces each, all flown in one batch by
    make_policy(n_kites) (a pumping controller, or a baseline)."""
    from kite_mj.rollout import fly
    from kite_mj.sim import steps as to_steps
    from kite_mj.wind import PRESETS, Wind

    gusty = PRESETS["gusty"]
    steps = to_steps(task.default_seconds if seconds is None else seconds, kite.timestep)
    winds, seeds = [], []
    for k, v in enumerate(speeds):
        model = dataclasses.replace(gusty, base_speed=float(v), max_speed=max(gusty.max_speed, float(v)))
        wind = Wind(phases=((model, math.inf),), name=f"gusty around {v} m/s")
        s = first_seed + 1000 * k + np.arange(traces)
        winds.append(wind.traces(steps, kite.timestep, s))
        seeds.append(s)
    winds = np.concatenate(winds)
    flight = fly(kite, make_policy(len(winds)), winds, np.concatenate(seeds), record=True, task=task)
    reference = PowerReference.of(kite, task.config)
    out = []
    for k, v in enumerate(speeds):
        flights = [analyze_power(flight.record, k * traces + j, reference) for j in range(traces)]
        out.append({"wind_speed": float(v), "net_power": float(np.mean([f.net_power for f in flights])),
                    "cycle_power": float(np.mean([f.cycle_power for f in flights])),
                    "traction_power": float(np.mean([f.traction_power for f in flights])),
                    "crash_rate": float(np.mean([f.crashed or f.diverged for f in flights])),
                    # the whole kite with its lines' drag at the stroke's mid length
                    "loyd_power": reference.loyd(float(v), 0.5 * (task.config.min_length
                                                                  + task.config.max_length))["power_W"]})
    return out
