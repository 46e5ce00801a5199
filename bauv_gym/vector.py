"""Native vector envs: N vehicles stepped as arrays through the single env's own functions.

``gym.make_vec("BAUVDive-v0", num_envs=N)`` gives :class:`BAUVDiveVectorEnv`. Each vehicle has
its own random generator, seeded as ``SyncVectorEnv`` seeds N single envs (``seed + i``), its own
randomised fins, reference and time, so that N single envs and one vector env given the same seeds
and actions return the same numbers (tests/test_vector.py). A step is one call of
``accel.vector_step_kernel``: with numba, ``stepping.vector_step`` compiled with ``prange``, which
runs the single env's own one-vehicle functions (stage inputs, RK4 or the linear update,
termination, reward, end fin load) vehicle by vehicle on numba's threads (``NUMBA_NUM_THREADS``);
without it, ``stepping.batch_step``, the same functions on (n, N) arrays. Observations are the
pure task functions of :mod:`bauv_gym.envs`. Only the bookkeeping (which vehicle is at which
step) lives here.

Autoreset: ``AutoresetMode.NEXT_STEP`` (Gymnasium 1.x default). The step after a vehicle
terminates or truncates resets it, ignores its action and returns its first observation with
reward 0. Infos are dicts of arrays with ``_key`` masks, as ``SyncVectorEnv`` builds them.
``reset(options=...)`` takes ``reset_mask`` (bool, shape (N,)) and the single env's options, which
then apply to every vehicle it resets.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .accel import vector_step_kernel
from .actuator import rest_state
from .disturbances import LOAD_FIELDS, current_step, disturbance_load, load_parameters, wave_sine
from .envs import BAUVDiveEnv, BAUVEnv, BAUVYawEnv, Episode, checked_actions, observation_entries
from .fins import fourier_basis
from .integrate import BIAS_ANGLE, DISTURBANCE_FORCE, DISTURBANCE_MOMENT, N_STAGE_INPUTS
from .realism import StageSettings
from .sensors import NOISE_BLOCK_STEPS, measured_state, noise_block

RESET_MASK = "reset_mask"


class BAUVVectorEnv(VectorEnv):
    """N vehicles of one plane; keyword arguments as the single env (see BAUVDiveEnv / BAUVYawEnv)."""

    metadata: ClassVar[dict[str, Any]] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}
    single_env_class: ClassVar[type[BAUVEnv]]

    def __init__(self, num_envs: int = 1, **kwargs: Any):
        if int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs={num_envs!r} is not valid; it must be an integer >= 1")
        if kwargs.get("render_mode") is not None:
            raise ValueError("the vector env does not render; make single envs with render_mode='rgb_array'")
        kwargs.pop("render_mode", None)
        # One single env holds the validated configuration and the per-episode draw; it is never stepped.
        self.template = self.single_env_class(**kwargs)
        self.num_envs = n = int(num_envs)
        self.render_mode = None
        self.single_action_space = self.template.action_space
        self.single_observation_space = self.template.observation_space
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)

        t = self.template
        plane = t.spec_plane
        n_state = len(plane.state_names)
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._x = np.zeros((n_state, n))
        self._step_index = np.zeros(n, dtype=np.int64)
        self._target = np.zeros(n)
        # each vehicle's fin scale as its episode drew or was given it: a float or a (9, 4) array
        self._fin_scale: list[float | np.ndarray] = [1.0] * n
        self._fin_scale_values = np.ones((n, 9, 4))  # the same, as per-coefficient factors (the info reads these)
        self._scalar_fin_scales = np.ones(n, dtype=bool)
        self._fin_scale_scalars = np.ones(n)  # the scalar ones (or the first factor)
        self._true_plants = [t.nominal_plant] * n  # each vehicle's randomised plant (analysis and oracles only)
        self._true_disturbances: list = [None] * n
        self._fins_matrix = np.broadcast_to(t.nominal_plant.fins.as_matrix(), (n, 9, 4)).copy()
        periods = t._steps_per_fin_period or 0
        # Per-vehicle fin tables, stored rolled so that column `clock % P` holds every vehicle's table
        # for the step about to be taken (vehicle i at step k_i): a step reads one slice, no gather.
        # Layout (phase, vehicle, stage, column): one vehicle's table of a step is contiguous (the kernel reads it whole).
        self._clock = 0
        self._loads = np.zeros((periods, n, 2 * t.substeps + 1, 4))
        self._clipped_actions = np.zeros(n, dtype=np.int64)
        self._autoreset = np.zeros(n, dtype=bool)
        self._needs_reset = True
        # the realism layer's per-vehicle state (see the single env's fields of the same names)
        realism = t.realism
        self._end_inputs = np.zeros((N_STAGE_INPUTS, n))  # each vehicle's stage inputs at its step's end (the kernel writes them)
        self._actuator = rest_state(realism.actuator, n)
        self._load_parameters = np.zeros((len(LOAD_FIELDS), n))
        self._current_mean = np.zeros(n)
        self._current = np.zeros(n)
        self._sensor_bias = np.zeros((n_state, n))
        self._noise_std = realism.noise_std[:, None]
        self._noise = np.zeros((n, NOISE_BLOCK_STEPS, n_state + 1)) if realism.needs_noise_block else None
        if t.model == "linear":
            n_lin = n_state
            self._A_d = np.eye(n_lin)
            self._G_a = np.zeros((n, n_lin, 9))
            self._G_b = np.zeros((n, n_lin, 9))
            self._B_table = np.zeros((periods, n, n_lin))  # rolled like self._loads, (phase, vehicle, state)
            self._D_table = np.zeros((periods, n, n_lin))
        else:  # the kernel's linear arguments, unused
            self._A_d = np.zeros((1, 1))
            self._B_table = self._D_table = np.zeros((1, 1, 1))
        a = realism.actuator
        self._stage_settings = StageSettings(t._stage_offsets, t._lag_decay, t.control_period, a.rate_limit, a.time_constant,
                                             a.max_bias_angle, t._ideal_inputs, t._has_load, t._has_current)
        self._step_kernel = vector_step_kernel(plane.derivatives)

    def __getstate__(self) -> dict[str, Any]:  # the step kernel does not pickle; __setstate__ fetches it again
        return {key: value for key, value in self.__dict__.items() if key != "_step_kernel"}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._step_kernel = vector_step_kernel(self.template.spec_plane.derivatives)

    # ----- read-only views ---------------------------------------------------------
    @property
    def state(self) -> np.ndarray:
        """Plant states, shape (N, n), order `single_env_class.spec_plane.state_names`."""
        return self._x.T.copy()

    @property
    def time(self) -> np.ndarray:
        return self._step_index * self.template.control_period

    @property
    def target(self) -> np.ndarray:
        return self._target.copy()

    @property
    def true_plants(self) -> tuple:
        """Each vehicle's randomised plant of its current episode (as the single env's `true_plant`)."""
        return tuple(self._true_plants)

    @property
    def true_disturbances(self) -> tuple:
        """Each vehicle's disturbance draw or None (as the single env's `true_disturbance`)."""
        return tuple(self._true_disturbances)

    # ----- Gymnasium API -----------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif _is_seed(seed):
            seeds = [int(seed) + i for i in range(n)]
        elif isinstance(seed, (list, tuple, np.ndarray)) and all(s is None or _is_seed(s) for s in seed):
            seeds = [None if s is None else int(s) for s in seed]
            if len(seeds) != n:
                raise ValueError(f"seed list has {len(seeds)} entries; expected num_envs={n}")
        else:
            raise ValueError(f"seed={seed!r} is not valid; give None, an integer >= 0 or a list of {n} of them (or None)")
        if options is not None and not isinstance(options, dict):
            raise ValueError(f"options={options!r} is not valid; it must be a dict")
        options = {} if options is None else dict(options)
        mask = options.pop(RESET_MASK, None)
        if mask is None:
            mask = np.ones(n, dtype=bool)
        else:
            mask = np.asarray(mask)
            if mask.shape != (n,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(f"options['{RESET_MASK}'] must be a bool array of shape ({n},) with a True entry")
        indices = np.flatnonzero(mask)
        self._reset_envs(indices, [seeds[i] for i in indices], options)
        self._autoreset[indices] = False
        self._needs_reset = False
        every = np.arange(n)
        zeros = np.zeros(n)
        infos = self._infos(zeros, self._start_fin_loads(every), zeros, self._start_disturbance_load(every), self._current.copy(), mask)
        return self._observation(), infos

    def step(self, actions):
        if self._needs_reset:
            raise RuntimeError("call reset() before step()")
        t = self.template
        n = self.num_envs
        resetting = self._autoreset
        beta = checked_actions(actions, n, t.max_bias_angle)[:, 0]
        beta[resetting] = 0.0  # ignored, as SyncVectorEnv ignores the action of a resetting env
        clipped = np.abs(beta) > t.max_bias_angle
        beta = np.where(clipped, np.copysign(t.max_bias_angle, beta), beta)

        k = self._step_index
        loads, column = self._stage_loads(k)
        B_table, D_table = self._linear_tables(k)
        reward, terminated = np.empty(n), np.empty(n, dtype=bool)
        fin_loads = (np.empty(n), np.empty(n))  # net fin force and moment at the end of the step, as the single env's info
        # stage inputs, plant update (self._x in place), termination, reward; a terminated state is made finite
        # (a vehicle that autoresets below may be one step past its reference table; its values are discarded)
        self._step_kernel(
            self._x, beta, k, loads, column, self._end_inputs, *self._actuator, self._load_parameters, self._current,
            self._stage_settings, t._h, t._coefficients, t.model == "linear", self._A_d, B_table, D_table, t._envelope,
            t.spec_plane.output_index, self._target, t._reference_shape, t._reward_params, t.d_cg, reward, terminated, *fin_loads,
        )
        self._clipped_actions += clipped
        acting_current = self._current
        self._current = self._next_current(k)
        k = k + 1
        truncated = ~terminated & (k >= t.max_episode_steps)
        self._step_index = k
        self._clock += 1
        if self._noise is not None:  # (a vehicle that autoresets draws its new episode instead, as a single env would)
            self._refill_noise(np.flatnonzero((k % NOISE_BLOCK_STEPS == 0) & ~resetting))
        applied = self._end_inputs[BIAS_ANGLE].copy()
        end_load = (self._end_inputs[DISTURBANCE_FORCE].copy(), self._end_inputs[DISTURBANCE_MOMENT].copy())

        if resetting.any():
            indices = np.flatnonzero(resetting)
            self._reset_envs(indices, [None] * len(indices), {})
            reward[indices] = 0.0
            terminated[indices] = False
            truncated[indices] = False
            beta[indices] = 0.0
            applied[indices] = 0.0
            fin_loads[0][indices], fin_loads[1][indices] = self._start_fin_loads(indices)
            start_load = self._start_disturbance_load(indices)
            end_load[0][indices], end_load[1][indices] = start_load
            acting_current = np.where(resetting, self._current, acting_current)
        self._autoreset = terminated | truncated
        infos = self._infos(beta, fin_loads, applied=applied, load=end_load, current=acting_current)
        return self._observation(), reward, terminated, truncated, infos

    def close_extras(self, **kwargs: Any) -> None:
        self.template.close()

    # ----- helpers -------------------------------------------------------------
    def _reset_envs(self, indices: np.ndarray, seeds: list[int | None], options: dict[str, Any]) -> None:
        """Draw new episodes for `indices`, each from its own generator (as the single env's reset)."""
        t = self.template
        shift = self._clock % t._steps_per_fin_period if t._steps_per_fin_period else 0
        episodes: list[Episode] = []
        for i, seed in zip(indices, seeds):
            if seed is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(seed)
            episodes.append(t._draw_episode(self._rngs[i], options))
        for i, episode in zip(indices, episodes):
            self._x[:, i] = episode.initial_state
            realism = episode.realism
            self._load_parameters[:, i] = load_parameters(realism.disturbance)
            if realism.disturbance is not None:
                self._current_mean[i] = realism.disturbance.current_mean
                self._current[i] = realism.disturbance.current_start
            self._sensor_bias[:, i] = realism.sensor_bias
            if realism.noise is not None:
                self._noise[i] = realism.noise
            self._target[i] = episode.target
            self._fin_scale[i] = episode.fin_scale
            self._fin_scale_values[i] = episode.fin_scale
            self._scalar_fin_scales[i] = isinstance(episode.fin_scale, float)
            self._fin_scale_scalars[i] = self._fin_scale_values[i, 0, 0]
            self._true_plants[i], self._true_disturbances[i] = episode.true_plant, realism.disturbance
            self._fins_matrix[i] = episode.true_plant.fins.as_matrix()
            self._loads[:, i] = np.roll(episode.loads, shift, axis=0)
            if t.model == "linear":
                hold, phase_tables = episode.linear_tables
                self._A_d = hold.A_d  # the hull is not randomised: the same for every vehicle
                self._G_a[i], self._G_b[i] = hold.G_a, hold.G_b
                if phase_tables is not None:
                    self._B_table[:, i], self._D_table[:, i] = (np.roll(table, shift, axis=0) for table in phase_tables)
        self._step_index[indices] = 0
        self._clipped_actions[indices] = 0
        for field in self._actuator:  # at rest
            field[..., indices] = 0.0
        self._end_inputs[:, indices] = 0.0  # the applied angle observed at reset is the rest angle

    def _stage_loads(self, step_index: np.ndarray) -> tuple[np.ndarray, int]:
        """(tables, column): fin load tables at the RK4 stage times of each vehicle's step are tables[column], (N, S, 4)."""
        t = self.template
        if t._steps_per_fin_period is not None:
            return self._loads, self._clock % t._steps_per_fin_period
        offsets = np.arange(2 * t.substeps + 1) * t._h / 2.0
        phi = fourier_basis(t.nominal_plant.fin_omega, step_index[:, None] * t.control_period + offsets)
        return np.matmul(phi, self._fins_matrix)[None], 0  # = fin_load_table per vehicle

    def _linear_tables(self, step_index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(B_d, D_d) of model="linear", shape (P, N, n), this step's at the column _stage_loads gives."""
        t = self.template
        if t.model != "linear" or t._steps_per_fin_period is not None:
            return self._B_table, self._D_table
        phi = fourier_basis(t.nominal_plant.fin_omega, step_index * t.control_period)  # (N, 9)
        return np.einsum("nij,nj->ni", self._G_b, phi)[None], np.einsum("nij,nj->ni", self._G_a, phi)[None]

    def _fin_loads(self, table_rows: np.ndarray, bias_angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Net fin force and moment of each vehicle (fins.fin_load, fins.net_fin_load) for one load-table row each."""
        t = self.template
        f_p, m_p = t._net_fin_load_of_row(np.ascontiguousarray(table_rows), np.ascontiguousarray(bias_angle, dtype=float), t.d_cg)
        return np.array(f_p, dtype=float), np.array(m_p, dtype=float)

    def _start_fin_loads(self, envs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The reset info's fin load: first stage row of step 0, beta = 0 (as the single env's reset)."""
        t = self.template
        if t._steps_per_fin_period is not None:
            rows = self._loads[self._clock % t._steps_per_fin_period, envs, 0]  # the step about to be taken
        else:
            rows = np.stack([fin_load_table_row(self._fins_matrix[i], t, 0.0) for i in envs])
        return self._fin_loads(rows, np.zeros(len(envs)))

    def _observation(self) -> np.ndarray:
        t = self.template
        k = self._step_index
        measured = self._measured()
        y = measured[t.spec_plane.output_index]
        ref = self._target * t._reference_shape[k]
        sin_phase, cos_phase = t._phase_table[:, k]
        x = measured if t.observation_mode == "state" else None
        entries = observation_entries(y, ref, sin_phase, cos_phase, x)
        if t.observes_applied_angle:
            entries.append(self._end_inputs[BIAS_ANGLE])
        with np.errstate(over="ignore", invalid="ignore"):
            obs = np.stack(entries, axis=1).astype(np.float32)
        space = self.single_observation_space
        return np.minimum(np.maximum(obs, space.low, out=obs), space.high, out=obs)

    def _start_disturbance_load(self, envs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The disturbance load at t = 0 (the reset info, as the single env's)."""
        loads = [disturbance_load(wave_sine(0.0, p[4], p[5]), *p[:4]) for p in (self._load_parameters[:, i].tolist() for i in envs)]
        return np.array([f for f, _ in loads], dtype=float).reshape(-1), np.array([m for _, m in loads], dtype=float).reshape(-1)

    def _next_current(self, step_index: np.ndarray) -> np.ndarray:
        """The current held over the next step (Gauss-Markov update with each vehicle's draw of this step)."""
        if not self.template._has_current or self._noise is None:
            return self._current
        decay, drive = self.template._current_decay
        noise = self._noise[np.arange(self.num_envs), step_index % NOISE_BLOCK_STEPS, -1]
        return current_step(self._current, self._current_mean, decay, drive, noise)

    def _refill_noise(self, envs) -> None:
        """A new block of normal draws, from its own generator, for each vehicle that used up its block."""
        for i in envs:
            self._noise[i] = noise_block(self._rngs[i], self._noise.shape[2])

    def _measured(self) -> np.ndarray:
        t = self.template
        if not t._has_sensor_noise:
            return self._x
        if self._noise is None:
            return measured_state(self._x, self._sensor_bias, self._noise_std, 0.0)
        rows = self._noise[np.arange(self.num_envs), self._step_index % NOISE_BLOCK_STEPS, :-1].T  # (n, N)
        return measured_state(self._x, self._sensor_bias, self._noise_std, rows)

    def _fin_scale_info(self) -> np.ndarray:
        """(N,) when every vehicle has a scalar fin scale, else (N, 9, 4) per-coefficient factors."""
        if self._scalar_fin_scales.all():
            return self._fin_scale_scalars.copy()
        return self._fin_scale_values.copy()

    def _infos(self, bias_angle: np.ndarray, fin_loads: tuple[np.ndarray, np.ndarray], applied: np.ndarray, load, current, mask: np.ndarray | None = None) -> dict[str, Any]:
        t = self.template
        k = self._step_index
        ref = self._target * t._reference_shape[k]
        y = self._x[t.spec_plane.output_index]
        values = {
            "time": k * t.control_period,
            "reference": ref,
            "tracking_error": y - ref,
            "bias_angle": bias_angle,
            "applied_bias_angle": applied,
            "true_output": y.copy(),
            "fin_scale": self._fin_scale_info(),
            "fin_force": fin_loads[0],
            "fin_moment": fin_loads[1],
            "disturbance_force": load[0],
            "disturbance_moment": load[1],
            "current": np.array(current, dtype=float),
            "clipped_actions": self._clipped_actions.copy(),
            "target": self._target.copy(),
        }
        infos: dict[str, Any] = {}
        mask = np.ones(self.num_envs, dtype=bool) if mask is None else mask
        for key, value in values.items():
            infos[key] = np.asarray(value)
            infos[f"_{key}"] = mask.copy()
        return infos


def _is_seed(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 0


def fin_load_table_row(fins_matrix: np.ndarray, template: BAUVEnv, time: float) -> np.ndarray:
    """One row of fins.fin_load_table for a vehicle's true fin matrix."""
    return fourier_basis(template.nominal_plant.fin_omega, time) @ fins_matrix


class BAUVDiveVectorEnv(BAUVVectorEnv):
    __doc__ = "N dive-plane vehicles stepped as arrays; see BAUVDiveEnv and the module docstring." + BAUVVectorEnv.__doc__
    single_env_class = BAUVDiveEnv


class BAUVYawVectorEnv(BAUVVectorEnv):
    __doc__ = "N yaw-plane vehicles stepped as arrays; see BAUVYawEnv and the module docstring." + BAUVVectorEnv.__doc__
    single_env_class = BAUVYawEnv
