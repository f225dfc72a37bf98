"""Critic warm-up: a run started from another run's checkpoint with a longer discount
(``train_sac(start_from=..., critic_warmup=N)``) first fits its critics to the new discount on the
replay buffer it starts with, the policy held fixed, before any step in the env.

Why: the critics carry the source's values, which a discount of 0.95 keeps at about 20 steps of
reward; at 0.99 they should be about five times larger and reach five times further ahead. SAC
left to adjust them while the actor follows their gradients collapsed two precise policies
(97-100% within 2 cm) to 15-70% within 30K steps (session 16, ``sac-arc-w300-demos`` seeds 0
and 1 from 200K at gamma 0.99). Fitted on the buffer first, the critics answer the actor's first
update with values of the new discount.

The update is SAC's own critic step (stable-baselines3 ``SAC.train``) without the actor's and the
entropy coefficient's: soft Bellman targets from the target critics at the current policy and
entropy coefficient, the mean of the two critics' squared errors, Polyak-averaged targets.
"""

from __future__ import annotations

import math
import time


def mean_q(model, batch_size: int = 1024, batches: int = 4) -> float:
    """The critics' mean value of replay samples (state and action as stored; no update)."""
    import torch as th

    values = []
    with th.no_grad():
        for _ in range(batches):
            data = model.replay_buffer.sample(batch_size, env=model._vec_normalize_env)
            values += [float(q.mean()) for q in model.critic(data.observations, data.actions)]
    return sum(values) / len(values)


def _ent_coef(model):
    import torch as th

    if model.ent_coef_optimizer is not None and model.log_ent_coef is not None:
        return th.exp(model.log_ent_coef.detach())
    return model.ent_coef_tensor


def _current_and_target(model, data):
    import torch as th

    with th.no_grad():
        next_actions, next_log_prob = model.actor.action_log_prob(data.next_observations)
        next_q = th.cat(model.critic_target(data.next_observations, next_actions), dim=1)
        next_q = th.min(next_q, dim=1, keepdim=True)[0] - _ent_coef(model) * next_log_prob.reshape(-1, 1)
        discounts = getattr(data, "discounts", None)
        target = data.rewards + (1 - data.dones) * (model.gamma if discounts is None else discounts) * next_q
    return model.critic(data.observations, data.actions), target


def warm_up_critics(model, steps: int, batch_size: int, report_every: int = 10_000) -> tuple[float, float]:
    """``steps`` gradient steps on ``model``'s critics alone at its gamma and learning rate (the
    actor, the entropy coefficient and the step count untouched); prints its progress and
    returns the critics' mean value on the buffer (``mean_q``) before and after: a discount
    gamma puts values at about 1 / (1 - gamma) steps of reward, so a longer one moves them away
    from zero."""
    import torch.nn.functional as F
    from stable_baselines3.common.utils import polyak_update, update_learning_rate

    before = mean_q(model)
    print(f"[sac] warming up the critics at gamma {model.gamma}: {steps} updates, mean Q {before:.4g}")
    model.policy.set_training_mode(True)
    update_learning_rate(model.critic.optimizer, model.lr_schedule(model._current_progress_remaining))
    started = time.time()
    for step in range(1, steps + 1):
        current, target = _current_and_target(model, model.replay_buffer.sample(batch_size,
                                                                                env=model._vec_normalize_env))
        loss = 0.5 * sum(F.mse_loss(q, target) for q in current)
        model.critic.optimizer.zero_grad()
        loss.backward()  # type: ignore[union-attr]
        model.critic.optimizer.step()
        if step % model.target_update_interval == 0:
            polyak_update(model.critic.parameters(), model.critic_target.parameters(), model.tau)
            polyak_update(model.batch_norm_stats, model.batch_norm_stats_target, 1.0)
        if step % report_every == 0 and step < steps:
            print(f"[sac] critic warm-up: {step}/{steps} updates in {time.time() - started:.0f} s")
    model.policy.set_training_mode(False)
    after = mean_q(model)
    if not math.isfinite(after):
        raise FloatingPointError(f"the critics' mean value is {after} after the warm-up")
    print(f"[sac] critics warmed up in {time.time() - started:.0f} s: mean Q {before:.4g} -> {after:.4g}")
    return before, after
