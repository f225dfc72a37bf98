"""The stages that need no study server: retraining (``--retrain``), the held-out evaluation of
every planner and the learning curves. Each returns plain JSON-able data (cached by
``app.reproduce.cache``) and writes its files into the report folder."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from app.reproduce.cache import StageCache
from app.reproduce.config import ReproduceConfig
from planners.registry import PLANNER_NAMES
from study.shipped_clips import code_fingerprint, files_fingerprint


def shipped_artefacts_of(planners: tuple[str, ...] | list[str]) -> tuple[Path, ...]:
    """The files the shipped planners load (the evaluation and the clips depend on them), as each
    planner class names them (``planners.registry.artefacts``), so that no list here goes stale."""
    from planners.registry import artefacts

    return tuple(dict.fromkeys(path for name in planners for path in artefacts(name)))


@dataclass
class Artefacts:
    """The planners the run uses: the shipped ones, or those ``--retrain`` trained."""

    overrides: dict[str, Any]  # planner name -> planner object (empty: the shipped planners)
    fingerprint: str  # of every artefact the planners load
    curves_root: Path  # seed*/curve.csv of the SAC runs behind the `sac` planner (the paper's Fig. 5)
    retrained: bool = False
    reduced: tuple[str, ...] = ()  # what --retrain ran at less than the paper's settings

    @property
    def shipped_dir(self):
        """Shipped clips only fit the shipped planners (their fingerprint names the shipped artefacts)."""
        from study.shipped_clips import SHIPPED_CLIPS_DIR

        return None if self.retrained else SHIPPED_CLIPS_DIR


def shipped_artefacts(config: ReproduceConfig) -> Artefacts:
    # Every planner's, not only those evaluated: the studies' clips use the study files' planners.
    return Artefacts({}, files_fingerprint(shipped_artefacts_of(PLANNER_NAMES)), config.paper_curves)


# ---------------------------------------------------------------------- retraining
def retrain(cache: StageCache, config: ReproduceConfig) -> Artefacts:
    """BC and SAC (``RetrainConfig.sac_seeds`` seeds, Table I, on ``train_sac``'s default env,
    LegibleReach-v1) trained into ``<out>/artefacts``; each model is a stage of its own, and an
    interrupted SAC run resumes from its checkpoint (and replay buffer, deleted once it is done)."""
    from planners.base import make_planner
    from planners.bc import DEFAULT_TRAINING_DEMOS, BCConfig, train_bc
    from planners.sac import REPLAY_BUFFER, train_sac

    settings = config.retrain
    assert settings is not None
    root = Path(config.out_dir) / "artefacts"
    bc_dir = root / "bc"
    bc_config = BCConfig() if settings.bc_epochs is None else BCConfig(epochs=settings.bc_epochs)

    def train_bc_stage() -> dict:
        model = train_bc(config=bc_config, out_dir=bc_dir, demos_dir=DEFAULT_TRAINING_DEMOS)
        return {"summary": {k: v for k, v in model.summary.items() if k != "loss_curve_every_10"}}

    cache.run("retrain-bc", {"config": bc_config.to_dict(), "demos": files_fingerprint(DEFAULT_TRAINING_DEMOS)},
              train_bc_stage)
    for seed in range(settings.sac_seeds):
        out = root / "sac" / f"seed{seed}"

        def train_sac_stage(seed: int = seed, out: Path = out) -> dict:
            resume = (out / "checkpoint.zip").exists()
            policy = train_sac(seed=seed, steps=settings.sac_steps, out_dir=out, resume=resume)
            # The replay buffer (about 25 MB a seed at 200K) only serves a resume; the finished stage needs none.
            (out / REPLAY_BUFFER).unlink(missing_ok=True)
            return {"policy": str(policy)}

        cache.run(f"retrain-sac-seed{seed}", {"steps": settings.sac_steps, "seed": seed}, train_sac_stage)
    policy = root / "sac" / "seed0" / "policy.zip"
    overrides = {"bc": make_planner("bc", model_dir=bc_dir), "sac": make_planner("sac", policy_path=policy),
                 "rlmix": make_planner("rlmix", policy_path=policy)}
    return Artefacts(overrides, files_fingerprint((bc_dir, policy)) + files_fingerprint(shipped_artefacts_of(PLANNER_NAMES)),
                     root / "sac", retrained=True, reduced=tuple(settings.reduced))


# ---------------------------------------------------------------------- evaluation
def evaluation(cache: StageCache, config: ReproduceConfig, artefacts: Artefacts) -> dict:
    """Every planner x viewpoint on held-out scenes (``planners.evaluate``): the summary (native
    and equal-timing legibility, speed), the per-episode CSV, and what could not be loaded."""
    from planners.evaluate import ROW_FIELDS, EvaluationConfig, evaluate, load_planners, write_csv

    eval_config = EvaluationConfig(episodes=config.episodes, planners=tuple(config.planners))

    def compute() -> dict:
        loaded, skipped = load_planners([p for p in eval_config.planners if p not in artefacts.overrides])
        loaded.update({name: planner for name, planner in artefacts.overrides.items() if name in eval_config.planners})
        loaded = {name: loaded[name] for name in eval_config.planners if name in loaded}  # the registry's order
        result = evaluate(eval_config, loaded)
        csv_path = write_csv(result.rows, Path(config.out_dir) / "evaluation.csv", ROW_FIELDS)
        return {"episodes": eval_config.episodes, "viewpoints": list(eval_config.viewpoints),
                "seed_base": eval_config.seed_base, "summary": result.summary,
                "skipped": {**skipped, **result.skipped}, "csv": csv_path.name}

    parts = {"config": asdict(eval_config), "code": code_fingerprint(), "artefacts": artefacts.fingerprint}
    return cache.run("evaluation", parts, compute).value


# ---------------------------------------------------------------------- learning curves
def run_label(root: Path) -> str:
    """A run family in words: its folder, environment version, reward, seeds."""
    from planners.sac_runs import RunFolderError, describe_training, recorded_env, recorded_settings
    from robot.env import EnvConfig

    configs = sorted(root.glob("seed*/config.json"))
    try:
        env = (recorded_env(configs[0].parent) if configs else None) or EnvConfig()
    except RunFolderError as err:  # a label is no reason to stop the report
        return f"{root.name} (config.json unreadable: {err})"
    settings = recorded_settings(configs[0].parent) if configs else {}
    return f"{root.name} ({env.env_id}, {describe_training(env, settings)})"


def curves(cache: StageCache, config: ReproduceConfig, artefacts: Artefacts) -> dict:
    """Per SAC run family: the last evaluation of each seed (success, return), when success
    reached 95% for good, and Fig. 5 (mean +- SD over seeds) drawn from every family."""
    from app.reproduce.figures import learning_curves_figure
    from planners.curves import load_curves, steps_to_target

    roots = list(dict.fromkeys([artefacts.curves_root, *config.curve_roots]))
    roots = [root for root in roots if any(root.glob("seed*/curve.csv"))]

    def compute() -> dict:
        families = []
        for root in roots:
            runs = load_curves(root)
            seeds = []
            for seed, rows in runs.items():
                last, reached = rows[-1], steps_to_target(rows)
                seeds.append({"seed": seed, "steps": int(last["timesteps"]), "minutes": last["wall_minutes"],
                              "success": last["success_rate"], "success_10cm": last["success_rate_10cm"],
                              "return": last["mean_return"], "steps_to_95": reached[0] if reached else None})
            families.append({"root": str(root), "label": run_label(root), "paper": root == artefacts.curves_root,
                             "seeds": seeds, **_spread(seeds)})
        figure = learning_curves_figure({f["label"]: load_curves(Path(f["root"])) for f in families},
                                        Path(config.out_dir) / "fig5_learning_curves.png")
        return {"families": families, "figure": figure.name}

    # The labels come from each run's config.json (run_label): they count as inputs too.
    from planners import sac_runs

    parts = {"curves": [files_fingerprint(tuple(sorted(root.glob("seed*/curve.csv")))
                                          + tuple(sorted(root.glob("seed*/config.json")))) for root in roots],
             "roots": [str(r) for r in roots],
             "code": files_fingerprint((Path(__file__).with_name("figures.py"), Path(__file__), Path(sac_runs.__file__)))}
    return cache.run("curves", parts, compute).value


def _spread(seeds: list[dict]) -> dict:
    """Mean and SD over seeds of the last evaluation's success and return."""
    import numpy as np

    def stats(key: str) -> tuple[float, float]:
        values = np.array([s[key] for s in seeds], float)
        return (float(values.mean()), float(values.std())) if len(values) else (math.nan, math.nan)

    (success, success_sd), (ret, ret_sd) = stats("success"), stats("return")
    return {"final_success": success, "final_success_sd": success_sd, "final_return": ret, "final_return_sd": ret_sd,
            "final_steps": min((s["steps"] for s in seeds), default=0)}
