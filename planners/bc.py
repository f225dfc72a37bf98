"""Behaviour cloning on the legible demonstrations (paper Sec. III.B.2, Table II).

Policy: an MLP (tanh, 2 hidden layers of 40) from

    [goal (3), distraction (3), joint angles (6), viewpoint encoding (3)]   -> Table II's 15 inputs
    + [goal - tool tip (3), distraction - tool tip (3)]                      (``goal_relative``)

to the next joint state (6). Inputs are standardised; the network's output is the standardised
step to the next state (next = current + step), which is the same prediction made easier to
learn. The demonstrations are downsampled to one pair per 80 ms (a factor of 20 at 250 Hz,
12.5 Hz), which the paper found essential: on the raw data the policy jumped and halted.
Training: Adam, lr 1e-3, 1000 epochs, batch 1708 (the whole set when it is smaller), mean
squared error.

What the shipped model does beyond the paper (each a ``BCConfig`` field; docs/planners.md has
the measurements): input-noise augmentation (``state_noise``, ``noise_copies``), the tool tip's
view of the goal and the distraction as inputs (``goal_relative``), and training on the paper's
60 side/top demonstrations plus ``data/demos-views`` (100 more side and top, 400 from drawn
viewpoints; ``planners.demo_set``). DAgger (``dagger_rounds``, ``planners.bc_dagger``) is
available and off.

Rollout (``BCPlanner``): closed loop in the env with position servos. Every prediction period
(0.08 s = 2 env steps at 25 Hz) the policy sees the measured joint angles and predicts the next
joint state, which the servos track (held for the period), until the tool tip reaches the goal
or the episode's time limit.

Artefacts in ``data/bc/``: ``policy.pt`` (weights and normalisation, loaded with
``weights_only=True``) and ``config.json`` (configuration, feature layout, training summary).
"""


from __future__ import annotations

import functools
import json
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import torch
from torch import nn

from planners.demo_set import DEFAULT_VIEWS_DEMOS_DIR, VIEWS_SET_COMMAND
from planners.demos import DEFAULT_DEMOS_DIR, DemoError, DemoLibrary, Demonstration
from robot.env import EnvConfig, LegibleReachEnv
from robot.files import atomic_write
from robot.model import forward_kinematics, load_model
from robot.paths import shipped
from robot.rollout import rollout
from robot.scenario import Scenario
from robot.trajectory import Trajectory

DEFAULT_BC_DIR = shipped("data", "bc")
# The shipped model's training set: the paper's side and top demonstrations, and those beyond it.
DEFAULT_TRAINING_DEMOS = (DEFAULT_DEMOS_DIR, DEFAULT_VIEWS_DEMOS_DIR)
POLICY_FILE = "policy.pt"
CONFIG_FILE = "config.json"
FORMAT = "legible-bc/1"
# Table II's inputs; the joint angles must stay columns 6-11 (the residual step is taken from them).
FEATURES = ("goal_x", "goal_y", "goal_z", "distraction_x", "distraction_y", "distraction_z",
            *(f"joint{i}" for i in range(1, 7)), "view_x", "view_y", "view_z")
# Beyond the paper (``BCConfig.goal_relative``): where the objects are seen from the tool tip.
GOAL_RELATIVE_FEATURES = (*(f"tip_to_goal_{a}" for a in "xyz"), *(f"tip_to_distraction_{a}" for a in "xyz"))
JOINT_COLUMNS = slice(6, 12)
REGENERATE_HINT = "regenerate it with `legible train bc` (needs the demonstrations in data/demos/ and data/demos-views/)"


class BCArtefactError(RuntimeError):
    """The saved BC model is missing or unusable; the message says what and how to regenerate."""


@dataclass(frozen=True)
class BCConfig:
    """Table II of the paper, what the shipped model adds to it (commented), the rollout settings."""

    hidden: tuple[int, ...] = (40, 40)
    activation: str = "tanh"
    epochs: int = 1000
    batch_size: int = 1708  # the whole set when it is smaller
    learning_rate: float = 1e-3
    downsample: int = 20  # samples of a 250 Hz recording: 12.5 Hz (a demo at another rate keeps the 80 ms)
    use_all_offsets: bool = False  # also the 19 other phases of the downsampling (augmentation; off = paper)
    # Data augmentation beyond the paper (0 = the paper's pipeline, which gave 0% closed-loop success
    # here: the policy drifts off the 60 demonstrations and never recovers; see docs/planners.md).
    state_noise: float = 0.02  # rad, Gaussian noise on the input joint angles
    noise_copies: int = 4  # noisy copies of every pair when state_noise > 0 (the clean pairs stay too)
    residual: bool = True  # the net predicts the step to the next state
    # Beyond the paper: also input goal - tool tip and distraction - tool tip, so that "at the goal,
    # stay" is the same input in every scene (without: held-out misses rest 2-6 cm off the goal,
    # docs/planners.md). False = Table II's 15 inputs.
    goal_relative: bool = True
    dagger_rounds: int = 0  # beyond the paper: DAgger rounds after the fit (planners.bc_dagger); 0 = plain BC
    seed: int = 0
    threads: int = 1
    # rollout
    interpolate: bool = False  # spread each predicted step over the prediction period (hold it: better here)
    stop_on_success: bool = True

    def __post_init__(self) -> None:
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {sorted(ACTIVATIONS)}, got {self.activation!r}")
        if self.dagger_rounds < 0:
            raise ValueError(f"dagger_rounds must not be negative, got {self.dagger_rounds}")
        if self.epochs < 1 or self.batch_size < 1 or self.downsample < 1 or not self.hidden:
            raise ValueError("epochs, batch_size and downsample must be positive and hidden non-empty")
        if self.learning_rate <= 0:
            raise ValueError(f"learning_rate must be positive, got {self.learning_rate}")

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["hidden"] = list(self.hidden)
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> BCConfig:
        known = {f.name for f in fields(cls)}
        data = {k: v for k, v in data.items() if k in known}
        data.setdefault("goal_relative", False)  # a model saved before the field had Table II's inputs
        if "hidden" in data:
            data["hidden"] = tuple(data["hidden"])
        return cls(**data)


ACTIVATIONS: dict[str, Callable[[], nn.Module]] = {"tanh": nn.Tanh, "relu": nn.ReLU}


def feature_names(config: BCConfig) -> tuple[str, ...]:
    return (*FEATURES, *GOAL_RELATIVE_FEATURES) if config.goal_relative else FEATURES


def build_mlp(config: BCConfig, n_out: int = 6) -> nn.Sequential:
    layers: list[nn.Module] = []
    width = len(feature_names(config))
    for hidden in config.hidden:
        layers += [nn.Linear(width, hidden), ACTIVATIONS[config.activation]()]
        width = hidden
    layers.append(nn.Linear(width, n_out))
    return nn.Sequential(*layers)


@functools.cache
def _kinematics() -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = load_model()
    return model, mujoco.MjData(model)


def tool_tips(joints: np.ndarray) -> np.ndarray:
    """Tool-tip positions (n, 3) of joint states (n, 6): forward kinematics on the arm's model."""
    model, data = _kinematics()
    return np.array([forward_kinematics(model, data, q)[0] for q in np.atleast_2d(joints)])


def features(scenario: Scenario, joints: np.ndarray, config: BCConfig | None = None) -> np.ndarray:
    """Policy input rows for joint states (T, 6) in ``scenario`` (``feature_names(config)``)."""
    config = config or BCConfig()
    joints = np.atleast_2d(np.asarray(joints, float))
    context = np.concatenate([scenario.goal, scenario.distraction]).astype(float)
    view = scenario.viewpoint.encoding().astype(float)
    n = len(joints)
    columns = [np.tile(context, (n, 1)), joints, np.tile(view, (n, 1))]
    if config.goal_relative:
        tips = tool_tips(joints)
        columns += [np.asarray(scenario.goal) - tips, np.asarray(scenario.distraction) - tips]
    return np.hstack(columns)


# ``BCConfig.downsample`` counts samples at the paper's recording rate.
RECORD_RATE = 250.0


def demo_stride(demo: Demonstration, config: BCConfig) -> int:
    """Samples of ``demo`` per prediction period (``downsample`` at 250 Hz, 4 at 50 Hz)."""
    stride = config.downsample * demo.rate / RECORD_RATE
    if abs(stride - round(stride)) > 1e-6 or round(stride) < 1:
        raise ValueError(f"demonstration {demo.name or demo.scenario} at {demo.rate:g} Hz has no whole number of "
                         f"samples per {config.downsample / RECORD_RATE * 1000:g} ms prediction period")
    return int(round(stride))


def build_dataset(demos: Sequence[Demonstration], config: BCConfig,
                  rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(inputs (N, 15), next joint states (N, 6)) from the downsampled demonstrations."""
    rng = rng or np.random.default_rng(config.seed)
    xs, ys = [], []
    for demo in demos:
        stride = demo_stride(demo, config)
        for offset in range(stride) if config.use_all_offsets else (0,):
            q = demo.joints[offset::stride]
            if len(q) < 2:
                continue
            xs.append(features(demo.scenario, q[:-1], config))
            ys.append(q[1:])
            # DART-style: a perturbed state is labelled with the demo's next state, so the
            # policy learns to steer back onto the demonstration after its own errors.
            for _ in range(config.noise_copies if config.state_noise > 0 else 0):
                noisy = q[:-1] + rng.normal(0.0, config.state_noise, q[:-1].shape)
                xs.append(features(demo.scenario, noisy, config))
                ys.append(q[1:])
    if not xs:
        raise ValueError("no training pairs: the demonstrations are shorter than the downsampling factor")
    return np.vstack(xs), np.vstack(ys)


@dataclass
class BCModel:
    """The network with its normalisation; ``predict`` maps inputs to next joint states."""

    config: BCConfig
    net: nn.Sequential
    x_mean: np.ndarray
    x_std: np.ndarray
    y_mean: np.ndarray
    y_std: np.ndarray
    summary: dict[str, Any] = field(default_factory=dict)

    def _target(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        raw = y - x[:, JOINT_COLUMNS] if self.config.residual else y
        return (raw - self.y_mean) / self.y_std

    @torch.no_grad()
    def predict(self, x: np.ndarray) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, float))
        inp = torch.as_tensor((x - self.x_mean) / self.x_std, dtype=torch.float32)
        out = self.net(inp).numpy().astype(float) * self.y_std + self.y_mean
        return out + x[:, JOINT_COLUMNS] if self.config.residual else out

    def next_joints(self, scenario: Scenario, joints: np.ndarray) -> np.ndarray:
        return self.predict(features(scenario, joints, self.config))[0]

    # ------------------------------------------------------------------ files
    def save(self, directory: str | Path = DEFAULT_BC_DIR) -> Path:
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        payload = {"format": FORMAT, "state_dict": self.net.state_dict(),
                   **{k: torch.as_tensor(getattr(self, k)) for k in ("x_mean", "x_std", "y_mean", "y_std")}}
        meta = {"format": FORMAT, "features": list(feature_names(self.config)),
                "outputs": [f"next_joint{i}" for i in range(1, 7)], "config": self.config.to_dict(), "summary": self.summary}
        atomic_write(directory / POLICY_FILE, lambda f: torch.save(payload, f))
        atomic_write(directory / CONFIG_FILE, lambda f: f.write(json.dumps(meta, indent=2).encode()))
        return directory

    @classmethod
    def load(cls, directory: str | Path = DEFAULT_BC_DIR) -> BCModel:
        directory = Path(directory)
        missing = [name for name in (POLICY_FILE, CONFIG_FILE) if not (directory / name).exists()]
        if missing:
            raise BCArtefactError(f"the BC model in {directory} is incomplete: {', '.join(missing)} missing; {REGENERATE_HINT}")
        try:
            meta = json.loads((directory / CONFIG_FILE).read_text())
            if meta.get("format") != FORMAT:
                raise ValueError(f"format {meta.get('format')!r}, expected {FORMAT!r}")
            config = BCConfig.from_dict(meta["config"])
            if meta.get("features") != list(feature_names(config)):
                raise ValueError(f"it was trained on features {meta.get('features')}, this code uses "
                                 f"{list(feature_names(config))} for its configuration")
        except (ValueError, KeyError, TypeError) as err:
            raise BCArtefactError(f"{directory / CONFIG_FILE} is corrupt or incompatible ({err}); {REGENERATE_HINT}") from err
        try:
            payload = torch.load(directory / POLICY_FILE, map_location="cpu", weights_only=True)
            if payload.get("format") != FORMAT:
                raise ValueError(f"format {payload.get('format')!r}, expected {FORMAT!r}")
            net = build_mlp(config)
            net.load_state_dict(payload["state_dict"])
            stats = {k: payload[k].numpy().astype(float) for k in ("x_mean", "x_std", "y_mean", "y_std")}
        except Exception as err:  # torch raises many kinds on a damaged file
            detail = (str(err).strip().splitlines() or [""])[0][:160]
            raise BCArtefactError(f"{directory / POLICY_FILE} is corrupt or does not match {CONFIG_FILE} "
                                  f"({type(err).__name__}: {detail}); {REGENERATE_HINT}") from err
        net.eval()
        return cls(config, net, summary=meta.get("summary", {}), **stats)


# Below this spread a column counts as constant in the training set.
CONSTANT_COLUMN_STD = 1e-8


def standardisation(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-column mean and scale. A column that is constant in the training data (e.g. a view
    direction component that is 0 for both side and top) is centred but not scaled: dividing by
    a clamped tiny spread would turn any unseen value into a huge input (0.7 / 1e-6 = 700,000)."""
    std = values.std(0)
    return values.mean(0), np.where(std > CONSTANT_COLUMN_STD, std, 1.0)


def train_bc(demos: Sequence[Demonstration] | None = None, config: BCConfig = BCConfig(),
             out_dir: str | Path | None = DEFAULT_BC_DIR,
             demos_dir: str | Path | Sequence[str | Path] = DEFAULT_TRAINING_DEMOS,
             progress: bool = True) -> BCModel:
    """Fit the BC policy (seeded) on the demonstrations (``demos``, or every one in ``demos_dir``,
    one folder or several), with ``config.dagger_rounds`` rounds of DAgger after it, and save it
    to ``out_dir`` (``None``: do not save)."""
    torch.set_num_threads(config.threads)
    rng = np.random.default_rng(config.seed)
    if demos is None:
        folders = [demos_dir] if isinstance(demos_dir, (str, Path)) else list(demos_dir)
        demos = [demo for folder in folders for demo in _library(Path(folder)).all()]
    x, y = build_dataset(demos, config, rng)
    model = fit_bc(x, y, config, progress, "BC epochs")
    model.summary["demos"] = len(demos)
    if config.dagger_rounds:
        from planners.bc_dagger import dagger

        model = dagger(model, demos, x, y, rng, progress)
    if out_dir is not None:
        model.save(out_dir)
    return model


def _library(folder: Path) -> DemoLibrary:
    try:
        return DemoLibrary.load(folder)
    except DemoError as err:
        if folder == DEFAULT_VIEWS_DEMOS_DIR:
            raise DemoError(f"{err}; the set beyond side and top is recorded with `{VIEWS_SET_COMMAND}`") from err
        raise


def fit_bc(x: np.ndarray, y: np.ndarray, config: BCConfig, progress: bool = True,
           label: str = "BC epochs") -> BCModel:
    """A fresh network fitted (seeded) to the pairs (inputs x, next joint states y)."""
    torch.manual_seed(config.seed)
    x_mean, x_std = standardisation(x)
    model = BCModel(config, build_mlp(config), x_mean, x_std, np.zeros(6), np.ones(6))
    raw = y - x[:, JOINT_COLUMNS] if config.residual else y
    model.y_mean, model.y_std = standardisation(raw)
    inputs = torch.as_tensor((x - x_mean) / x_std, dtype=torch.float32)
    targets = torch.as_tensor(model._target(x, y), dtype=torch.float32)
    optimiser = torch.optim.Adam(model.net.parameters(), lr=config.learning_rate)
    loss_fn = nn.MSELoss()
    batch = min(config.batch_size, len(inputs))
    generator = torch.Generator().manual_seed(config.seed)
    losses: list[float] = []
    started = time.perf_counter()
    epochs: Any = range(config.epochs)
    bar = None
    if progress:
        from robot.progress import track

        bar = track(epochs, label, unit="epoch")
        epochs = bar
    model.net.train()
    for epoch in epochs:
        order = torch.randperm(len(inputs), generator=generator)
        total = 0.0
        for start in range(0, len(inputs), batch):
            idx = order[start:start + batch]
            optimiser.zero_grad()
            loss = loss_fn(model.net(inputs[idx]), targets[idx])
            loss.backward()
            optimiser.step()
            total += loss.item() * len(idx)
        losses.append(total / len(inputs))
        if bar is not None and epoch % 50 == 0:
            bar.note(f"loss {losses[-1]:.4g}")
    model.net.eval()
    with torch.no_grad():
        final = float(loss_fn(model.net(inputs), targets))
        pred = model.predict(x)
    model.summary = {"samples": int(len(x)), "epochs": config.epochs, "batch_size": batch,
                     "final_loss": final, "final_rmse_rad": float(np.sqrt(np.mean((pred - y) ** 2))),
                     "loss_curve_every_10": [round(v, 6) for v in losses[::10]],
                     "train_seconds": round(time.perf_counter() - started, 2),
                     "torch": torch.__version__}
    return model


class BCPlanner:
    """Closed-loop rollout of the BC policy with position servos."""

    name = "bc"

    @classmethod
    def artefacts(cls) -> tuple[Path, ...]:
        """The trained model's folder (``legible train bc``)."""
        return (DEFAULT_BC_DIR,)

    def __init__(self, model_dir: str | Path | None = None, model: BCModel | None = None,
                 env_config: EnvConfig | None = None, record_rate: float = RECORD_RATE, **overrides: Any):
        torch.set_num_threads(1)
        # what its motions come from (planners.base.policy_of): None for a model given in memory
        self.policy_path = None if model is not None else Path(model_dir or DEFAULT_BC_DIR)
        model = model or BCModel.load(model_dir or DEFAULT_BC_DIR)
        # a copy with the overrides: the model passed in (and what it saves) keeps its own config
        self.model = replace(model, config=replace(model.config, **overrides)) if overrides else model
        self.env = LegibleReachEnv(replace(env_config or EnvConfig(), control_mode="position"))
        period = self.model.config.downsample / record_rate
        self.steps_per_prediction = max(1, int(round(period / self.env.dt)))

    def policy(self, scenario: Scenario) -> Callable[[np.ndarray, int], np.ndarray]:
        k, interpolate = self.steps_per_prediction, self.model.config.interpolate
        state: dict[str, np.ndarray] = {}

        def act(obs: np.ndarray, step: int) -> np.ndarray:
            if step % k == 0:
                current = obs[:6].astype(float)
                state["from"] = state.get("to", current)
                state["to"] = self.model.next_joints(scenario, current)
            if not interpolate:
                return state["to"]
            alpha = (step % k + 1) / k
            return (1 - alpha) * state["from"] + alpha * state["to"]

        return act

    def plan(self, scenario: Scenario, on_step=None) -> Trajectory:
        return rollout(self.env, self.policy(scenario), scenario, self.name,
                       stop_on_success=self.model.config.stop_on_success, on_step=on_step,
                       metadata={"steps_per_prediction": self.steps_per_prediction})
