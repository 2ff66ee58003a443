"""Neurocontrollers of the paper's section 2.2, evaluated for a population at once.

Both classes have 5 input neurons fed by the Table 1 readings divided by
SENSOR_SCALE (so that each is of order 1: unscaled newtons saturate the
network), and 7 fully connected interneurons (self-connections included,
weights of either sign). Interneuron OUTPUT_NEURON drives the motor:
command = sigmoid(its net input) - 0.5, in (-0.5, 0.5). A task with more
inputs or actuators (kite_mj.tasks.pumping) sets n_inputs and n_outputs: output k
is read from interneuron k the same way.

DTRNN (Eq. 6), per step:      a_j <- sigmoid(sum_k Win_jk x_k + sum_i W_ji a_i) - theta_j
CTRNN (Eq. 7), Euler at dt:   tau_j dy_j/dt = -y_j + sum_i W_ji sigmoid(y_i - theta_i) + sum_k Win_jk x_k
The DTRNN's command uses the output neuron's net input (the threshold would
only shift and narrow its range); the CTRNN's is sigmoid(y_out - theta_out) - 0.5.

Genome: a flat vector of genes in [-1, 1], in the order (Win (7 x 5),
W (7 x 7), theta (7,)[, tau (7,)]), each mapped linearly to +-weight_range
and +-threshold_range, and tau log-linearly to tau_range.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib

import numba
import numpy as np

from kite_mj.checkpoint import atomic_write_text

# Typical magnitudes of the readings (kite_mj.sensors order): tensions of a
# few hundred newtons, differences of about a hundred, angles in radians,
# rear-line elevation differences of a tenth of a radian.
SENSOR_SCALE = np.array([300.0, 100.0, 1.0, 1.0, 0.1])
N_INPUTS = 5
OUTPUT_NEURON = 0
KINDS = ("dtrnn", "ctrnn")


@dataclasses.dataclass(frozen=True)
class NetworkSpec:
    """Shape and gene ranges of a controller class."""

    kind: str = "dtrnn"
    n_neurons: int = 7  # paper: "7 fully connected interneurons"
    weight_range: float = 5.0
    threshold_range: float | None = None  # default 1 (DTRNN) or 10 (CTRNN)
    tau_range: tuple[float, float] = (0.05, 2.0)  # s; the shortest is 12 physics steps
    n_inputs: int = N_INPUTS  # the task's readings
    n_outputs: int = 1  # actuators, read from interneurons 0 .. n_outputs - 1

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"controller must be one of {', '.join(KINDS)}, got {self.kind!r}")
        if self.n_neurons < 1:
            raise ValueError(f"n_neurons must be >= 1, got {self.n_neurons}")
        if self.n_inputs < 1 or not 1 <= self.n_outputs <= self.n_neurons:
            raise ValueError(f"need n_inputs >= 1 and 1 <= n_outputs <= n_neurons, got {self.n_inputs}, "
                             f"{self.n_outputs}")
        if not self.weight_range > 0 or (self.threshold_range is not None and not self.threshold_range > 0):
            raise ValueError("weight_range and threshold_range must be > 0")
        lo, hi = self.tau_range
        if not 0 < lo <= hi:
            raise ValueError(f"tau_range must satisfy 0 < lo <= hi, got {self.tau_range}")
        if self.threshold_range is None:  # resolved here so that equal specs compare equal
            object.__setattr__(self, "threshold_range", 1.0 if self.kind == "dtrnn" else 10.0)
        object.__setattr__(self, "tau_range", tuple(float(t) for t in self.tau_range))

    @property
    def thresholds(self) -> float:
        return float(self.threshold_range)

    @property
    def blocks(self) -> dict[str, int]:
        """Gene block name -> number of genes, in genome order."""
        n = self.n_neurons
        out = {"input_weights": n * self.n_inputs, "weights": n * n, "thresholds": n}
        if self.kind == "ctrnn":
            out["time_constants"] = n
        return out

    @property
    def genome_size(self) -> int:
        return sum(self.blocks.values())

    def gene_ranges(self) -> dict[str, list]:
        """Block -> [mapping, low, high]: what genes -1..1 become."""
        out = {
            "input_weights": ["linear", -self.weight_range, self.weight_range],
            "weights": ["linear", -self.weight_range, self.weight_range],
            "thresholds": ["linear", -self.thresholds, self.thresholds],
        }
        if self.kind == "ctrnn":
            out["time_constants"] = ["log", *self.tau_range]
        return out

    def decode(self, genomes: np.ndarray) -> dict[str, np.ndarray]:
        """Parameters of a population, genomes (N, genome_size) in [-1, 1]:
        input_weights (N, n, n_inputs), weights (N, n, n) [to, from], thresholds (N, n),
        time_constants (N, n) s (ones for the DTRNN)."""
        genomes = np.atleast_2d(np.asarray(genomes, dtype=float))
        if genomes.shape[1] != self.genome_size:
            raise ValueError(f"{self.kind} genomes need {self.genome_size} genes, got {genomes.shape[1]}")
        n, count = self.n_neurons, len(genomes)
        parts, start = {}, 0
        for name, size in self.blocks.items():
            parts[name] = genomes[:, start:start + size]
            start += size
        lo, hi = self.tau_range
        tau = (np.exp(np.log(lo) + (parts["time_constants"] + 1) / 2 * np.log(hi / lo))
               if self.kind == "ctrnn" else np.ones((count, n)))
        return {
            "input_weights": (parts["input_weights"] * self.weight_range).reshape(count, n, self.n_inputs),
            "weights": (parts["weights"] * self.weight_range).reshape(count, n, n),
            "thresholds": parts["thresholds"] * self.thresholds,
            "time_constants": tau,
        }

    def random_genomes(self, rng: np.random.Generator, count: int, centre_crossing: bool = False,
                       spread: float = 1.0) -> np.ndarray:
        """(count, genome_size) uniform in [-spread, spread] (the same draws at any spread); optionally CTRNN thresholds
        set to the centre-crossing condition (Mathayomchan & Beer 2002): each
        neuron's threshold is half the sum of its incoming interneuron weights,
        so that at rest every neuron sits at the steep middle of its sigmoid."""
        genomes = rng.uniform(-1.0, 1.0, (count, self.genome_size)) * spread
        if centre_crossing:
            if self.kind != "ctrnn":
                raise ValueError("centre_crossing applies to the ctrnn controller only")
            weights = self.decode(genomes)["weights"]
            theta = weights.sum(axis=2) / 2
            start = self.blocks["input_weights"] + self.blocks["weights"]
            genomes[:, start:start + self.n_neurons] = np.clip(theta / self.thresholds, -1, 1)
        return genomes

    def to_dict(self) -> dict:
        out = {"kind": self.kind, "n_neurons": self.n_neurons, "weight_range": self.weight_range,
               "threshold_range": self.thresholds, "tau_range": list(self.tau_range)}
        if (self.n_inputs, self.n_outputs) != (N_INPUTS, 1):  # figure-eight controller files stay as they were
            out.update(n_inputs=self.n_inputs, n_outputs=self.n_outputs)
        return out

    @classmethod
    def from_dict(cls, d: dict) -> "NetworkSpec":
        return cls(kind=d["kind"], n_neurons=int(d["n_neurons"]), weight_range=float(d["weight_range"]),
                   threshold_range=float(d["threshold_range"]), tau_range=tuple(d["tau_range"]),
                   n_inputs=int(d.get("n_inputs", N_INPUTS)), n_outputs=int(d.get("n_outputs", 1)))


@numba.njit(cache=True, nogil=True)
def _sigmoid(x):
    return 1.0 / (1.0 + math.exp(-x)) if x >= -700.0 else 0.0


@numba.njit(cache=True, nogil=True)
def dtrnn_step(x, w_in, w, theta, state, net, out):
    """One Eq. 6 step for N networks. x (N, 5) scaled inputs; w_in (N, n, 5);
    w (N, n, n); theta (N, n); state (N, n) activations, updated; net (N, n)
    scratch; out (N,) commands."""
    count, n = state.shape
    for i in range(count):
        for j in range(n):
            s = 0.0
            for k in range(x.shape[1]):
                s += w_in[i, j, k] * x[i, k]
            for m in range(n):
                s += w[i, j, m] * state[i, m]
            net[i, j] = s
        for j in range(n):
            state[i, j] = _sigmoid(net[i, j]) - theta[i, j]
        out[i] = _sigmoid(net[i, 0]) - 0.5


@numba.njit(cache=True, nogil=True)
def ctrnn_step(x, w_in, w, theta, tau, dt, state, fired, out):
    """One Euler step of Eq. 7 for N networks; state (N, n) y, updated;
    fired (N, n) scratch for sigmoid(y - theta); out (N,) commands."""
    count, n = state.shape
    for i in range(count):
        for j in range(n):
            fired[i, j] = _sigmoid(state[i, j] - theta[i, j])
        for j in range(n):
            s = -state[i, j]
            for k in range(x.shape[1]):
                s += w_in[i, j, k] * x[i, k]
            for m in range(n):
                s += w[i, j, m] * fired[i, m]
            state[i, j] += dt / tau[i, j] * s
        out[i] = _sigmoid(state[i, 0] - theta[i, 0]) - 0.5


@numba.njit(cache=True, nogil=True)
def network_step(readings, scale, x, ctrnn, w_in, w, theta, tau, dt, state, scratch, out):
    """NetworkPolicy.__call__ as one compiled function: scale the readings, step the networks."""
    for i in range(readings.shape[0]):
        for k in range(readings.shape[1]):
            x[i, k] = readings[i, k] / scale[k]
    if ctrnn:
        ctrnn_step(x, w_in, w, theta, tau, dt, state, scratch, out)
    else:
        dtrnn_step(x, w_in, w, theta, state, scratch, out)


@numba.njit(cache=True, nogil=True)
def network_outputs(ctrnn, state, scratch, theta, command, out):
    """out (N, k): every output after a network_step, read as output 0 is
    (the DTRNN's from the net inputs left in scratch, the CTRNN's from the
    updated states); column 0 is the step's command."""
    for i in range(out.shape[0]):
        out[i, 0] = command[i]
        for j in range(1, out.shape[1]):
            out[i, j] = _sigmoid(state[i, j] - theta[i, j] if ctrnn else scratch[i, j]) - 0.5


class NetworkPolicy:
    """A population of networks as a rollout Policy: network i steers kite i.

    input_scale: (n_inputs,) what each reading is divided by (default
    SENSOR_SCALE, the figure-eight task's). Returns (N,) commands for one
    output, (N, n_outputs) for more.
    """

    def __init__(self, spec: NetworkSpec, genomes: np.ndarray, timestep: float, input_scale=None):
        self.spec = spec
        self.params = spec.decode(genomes)
        self.timestep = float(timestep)
        self.count = len(self.params["thresholds"])
        self.scale = SENSOR_SCALE if input_scale is None else np.asarray(input_scale, dtype=float)
        if self.scale.shape != (spec.n_inputs,):
            raise ValueError(f"input_scale must have {spec.n_inputs} entries, got shape {self.scale.shape}")

    @classmethod
    def copies(cls, spec: NetworkSpec, genome: np.ndarray, n: int, timestep: float, input_scale=None):
        """One genome flying n kites (a champion on n traces)."""
        return cls(spec, np.tile(genome, (n, 1)), timestep, input_scale)

    def reset(self, n_kites: int) -> None:
        if n_kites != self.count:
            raise ValueError(f"{self.count} networks cannot steer {n_kites} kites")
        n = self.spec.n_neurons
        self.state = np.zeros((n_kites, n))
        self.scratch = np.zeros((n_kites, n))
        self.command = np.zeros(n_kites)
        self.outputs = np.zeros((n_kites, self.spec.n_outputs))
        self.x = np.zeros((n_kites, self.spec.n_inputs))

    def compiled_step(self) -> tuple:
        """The arguments of `network_step` for this population (after reset):
        the rollout calls it inside its own compiled step, the same arithmetic
        as __call__ without a Python call per step."""
        p = self.params
        ctrnn = self.spec.kind == "ctrnn"
        tau = p["time_constants"] if ctrnn else p["thresholds"]  # unused by the DTRNN; any array of that shape
        return (self.scale, self.x, ctrnn, p["input_weights"], p["weights"], p["thresholds"], tau,
                self.timestep, self.state, self.scratch, self.command)

    def __call__(self, time: float, readings: np.ndarray) -> np.ndarray:
        network_step(readings, *self.compiled_step())
        if self.spec.n_outputs == 1:
            return self.command
        network_outputs(self.spec.kind == "ctrnn", self.state, self.scratch, self.params["thresholds"], self.command,
                        self.outputs)
        return self.outputs


def save_controller(path: pathlib.Path, spec: NetworkSpec, genome: np.ndarray, **extra) -> None:
    """Write a controller JSON: class, genome, gene ranges and any extra fields."""
    doc = {"controller": spec.to_dict(), "genome": [float(g) for g in genome],
           "gene_ranges": spec.gene_ranges(), **extra}
    atomic_write_text(pathlib.Path(path), json.dumps(doc, indent=1) + "\n")


V3_TASK = "v3-pumping"  # the task a V3 controller file records (kite_mj.v3_evolution, scripts/evolve_v3.py)


def load_controller(path: pathlib.Path | str) -> tuple[NetworkSpec, np.ndarray, dict]:
    """(spec, genome (G,), the whole document) from a controller JSON (a run directory: its champion.json)."""
    path = pathlib.Path(path)
    if path.is_dir():
        path = path / "champion.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        spec = NetworkSpec.from_dict(doc["controller"])
        genome = np.asarray(doc["genome"], dtype=float)
    except OSError as err:
        hint = ""
        if path.name == "champion.json" and (path.parent / "best.json").is_file():
            hint = (f" (the run has not finished: {path.parent / 'best.json'} is its best so far; continue it with "
                    f"kite-mj evolve --resume {path.parent})")
        raise ValueError(f"cannot read controller {path}: {err.strerror}{hint}") from None
    except UnicodeDecodeError:  # a binary file, often a flight record (.npz) given for its controller
        raise ValueError(f"{path} is not a kite_mj controller file: it is binary, not JSON text "
                         "(a controller is the .json that evolve writes; a flight record .npz is not one)") from None
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
        raise ValueError(f"{path} is not a kite_mj controller file ({type(err).__name__}: {err})") from None
    if genome.shape != (spec.genome_size,) or not np.all(np.isfinite(genome)) or np.any(np.abs(genome) > 1):
        raise ValueError(f"{path}: genome must be {spec.genome_size} finite genes in [-1, 1]")
    under = doc.get("evolved_under", {})  # read by the CLI for the controller's kite and task
    if not isinstance(under, dict):
        raise ValueError(f"{path}: evolved_under must be a table of the run's settings, got {under!r}")
    for key, kind in (("kite", str), ("task", str), ("task_options", dict)):
        if key in under and not isinstance(under[key], kind):
            raise ValueError(f"{path}: evolved_under.{key} must be a {kind.__name__}, got {under[key]!r}")
    return spec, genome, doc
