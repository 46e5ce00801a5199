"""The comparison's policy table: its rows (controllers, shipped agents, designs) and their tracks' designs.

benchmarks.compare runs every row on every track; agents.validate runs the classical rows on the
validation split (agents.splits). A row names its controller by a string (a baselines name, or a
multi-seed agent of `SEED_AGENTS`): importing the table loads neither.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import tracks
from .tracks import ENV_IDS

# agents.train's staged PPO (agents/recipes/{dive,yaw}.json) over 5 training seeds on the RL ids with its agent view
# (agents/recipes/{dive,yaw}-seeds.json) under --models
MODEL_DIRS = {"BAUVDive-v0": "dive", "BAUVYaw-v0": "yaw"}
# multi-seed agents (agents/recipes/{dive,yaw}-rl.json, stock PPO on the RL ids over 5 training seeds) under --models
SEED_MODEL_DIRS = {"BAUVDive-v0": "dive-rl", "BAUVYaw-v0": "yaw-rl"}
# PPO trained for the realistic track (agents/recipes/yaw-rl-realistic.json: nominal and realistic vehicles, 6 / 8 Hz,
# frame stack; 5 seeds; yaw only); each multi-seed agent's controller -> its folders under --models
SEED_AGENTS = {"ppo": MODEL_DIRS, "ppo-rl": SEED_MODEL_DIRS, "ppo-rl-realistic": {"BAUVYaw-v0": "yaw-rl-realistic"}}
SEED_AGENT_TRAINING = {"ppo": "agents.train's staged PPO on the RL id's agent view", "ppo-rl": "stock PPO on the RL id",
                       "ppo-rl-realistic": "PPO on the realistic RL id's mix"}  # the observes column


@dataclass(frozen=True)
class PolicySpec:
    label: str
    controller: str  # baselines name, or a multi-seed agent (SEED_AGENTS)
    design: tuple[tuple[str, object], ...] = ()
    env_ids: tuple[str, ...] = ENV_IDS
    default: bool = True  # in the run unless --policies names others
    upper_bound: bool = False  # an oracle: shown next to the others, never ranked
    tuned_row: str | None = None  # baselines.tuned row: the design tuned for the track (TUNED_FOR), on top of `design`
    reference: bool = False  # thesis (or default) settings of a controller that has a tuned row: shown, ranked through its tuned row
    # (track, k): on that track only the first k cases of each env configuration (a documented subset, for cost)
    subset: tuple[tuple[str, int], ...] = ()
    # a multi-seed agent (SEED_AGENTS): every training seed runs every case; the tables show the shipped
    # (median) seed's episodes and the IQM over seeds (compare_report.seed_aggregate). train_seed: one seed's job
    seeds: bool = False
    train_seed: int | None = None

    @property
    def ranked(self) -> bool:
        return not (self.upper_bound or self.reference)


POLICIES = (
    PolicySpec("zero", "zero"),
    PolicySpec("adaptive-yaw (ch3)", "adaptive-yaw", env_ids=("BAUVYaw-v0",), reference=True),
    PolicySpec("servo k=0 (ch4/5)", "servo", (("k", 0),), reference=True),
    PolicySpec("servo k=2 (ch4/5)", "servo", (("k", 2),), reference=True),
    PolicySpec("adaptive-dive (ch6)", "adaptive-dive", env_ids=("BAUVDive-v0",), reference=True),
    PolicySpec("adaptive-dive tuned", "adaptive-dive", env_ids=("BAUVDive-v0",), tuned_row="adaptive-dive"),
    PolicySpec("adaptive-yaw tuned", "adaptive-yaw", env_ids=("BAUVYaw-v0",), tuned_row="adaptive-yaw"),
    PolicySpec("servo k=0 tuned", "servo", tuned_row="servo k=0"),
    PolicySpec("servo k=2 tuned", "servo", tuned_row="servo k=2"),
    PolicySpec("ppo", "ppo", seeds=True),
    PolicySpec("ppo-rl", "ppo-rl", seeds=True),
    PolicySpec("ppo-rl realistic", "ppo-rl-realistic", env_ids=("BAUVYaw-v0",), seeds=True),
    # realistic track: OSQP runs on most steps (the rate limit binds under sensor noise), 2-4 s of controller
    # CPU an episode (python -m benchmarks.studies.mpc_check --cost --per-group 2 --tracks realistic, at 98f4e33),
    # so there the MPCs run a subset: the first 10 cases of each fin frequency, 20 per plane
    PolicySpec("mpc", "mpc", subset=(("realistic", 10),), reference=True),
    PolicySpec("mpc tuned", "mpc", tuned_row="mpc", subset=(("realistic", 10),)),
    PolicySpec("mpc-oracle (true plant; upper bound)", "mpc-oracle", upper_bound=True, subset=(("realistic", 10),)),
)
POLICY_ORDER = [p.label for p in POLICIES]
# the tuned rows run the design tuned on the validation split of this track's conditions; held-out
# conditions were never tuned on, so there the nominal design shows how the tuning generalises
TUNED_FOR = {"nominal": "nominal", "held-out": "nominal", "realistic": "realistic"}


def design_of(spec: PolicySpec, case: tracks.Case) -> dict:
    """The design arguments of `spec` on `case`'s plane and track (baselines.tuned for the tuned rows)."""
    design = dict(spec.design)
    if spec.tuned_row is not None:
        from baselines.tuned import tuned_design

        design.update(tuned_design(spec.tuned_row, tracks.PLANE[case.env_id], TUNED_FOR[case.track]))
    return design


def observation_mode(spec: PolicySpec) -> str:
    if spec.controller in SEED_AGENTS:
        return "state"
    from baselines import controller_class

    return controller_class(spec.controller).observation_mode
