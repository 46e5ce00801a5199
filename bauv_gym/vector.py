"""Native vector envs: N vehicles stepped as arrays through the single env's own functions.

``gym.make_vec("BAUVDive-v0", num_envs=N)`` gives :class:`BAUVDiveVectorEnv`. Each vehicle has
its own random generator, seeded as ``SyncVectorEnv`` seeds N single envs (``seed + i``), its own
randomised fins, reference and time, so that N single envs and one vector env given the same seeds
and actions return the same numbers (tests/test_vector.py). A step is one call of
``accel.vector_step_kernel``: with numba, ``stepping.vector_step`` compiled with ``prange``, which
runs the single env's own one-vehicle functions (action clipping, stage inputs, RK4 or the linear
update, termination, reward, end fin load, current, observation and info rows: `task.write_observation`,
`stepping.step_info`) vehicle by vehicle on numba's threads (``NUMBA_NUM_THREADS``) into arrays
allocated once a step; without it, ``stepping.batch_step``, the same functions on (n, N) arrays.
Only the bookkeeping (autoresets, new noise blocks, the info dict) lives here: a few numpy calls
a step, whatever N.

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
from .disturbances import LOAD_FIELDS, DisturbanceDraw, disturbance_load, draw_values, wave_sine
from .envs import BAUVDiveEnv, BAUVEnv, BAUVYawEnv, checked_actions
from .fins import fourier_basis
from .ordered import matmul
from .integrate import BIAS_ANGLE, N_STAGE_INPUTS, N_WORK
from .realism import Generators, StageSettings
from .sensors import NOISE_BLOCK_STEPS, noise_block
from .stepping import CHUNK, INFO_ROWS, TERMINATED, TRUNCATED, step_info
from .task import ObservationSettings, write_observation

RESET_MASK = "reset_mask"
# Vehicles per vector env: each holds its rolled fin tables (16 phases x 9 stage rows x 4 doubles at the default settings,
# more with more sub-steps), its noise block with sensor noise (256 steps x 5 doubles) and its state: 5 to 15 KB, so 2**20
# vehicles take 5 to 15 GB; more is past one machine's memory
MAX_NUM_ENVS = 2**20


class BAUVVectorEnv(VectorEnv):
    """N vehicles of one plane (1 <= N <= MAX_NUM_ENVS = 2**20, a memory bound); keyword arguments as the single env (see
    BAUVDiveEnv / BAUVYawEnv)."""

    metadata: ClassVar[dict[str, Any]] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}
    single_env_class: ClassVar[type[BAUVEnv]]

    def __init__(self, num_envs: int = 1, **kwargs: Any):
        if int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs={num_envs!r} is not valid; it must be an integer >= 1")
        if num_envs > MAX_NUM_ENVS:  # before any allocation: 2**40 vehicles would end in a MemoryError
            raise ValueError(f"num_envs={num_envs!r} is not valid; it must be an integer in [1, {MAX_NUM_ENVS}] (memory: each "
                             "vehicle holds 5 to 15 KB of fin tables, noise and state at the default settings)")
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
        self._seeds: list[int | None] = [None] * n  # each generator's seed (np_random_seed)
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
        self._noise = np.zeros((n, NOISE_BLOCK_STEPS, n_state + 1)) if realism.needs_noise_block else None
        self._noise_or_none = self._noise if self._noise is not None else np.zeros((0, NOISE_BLOCK_STEPS, n_state + 1))  # (empty: none)
        self._current_decay = np.array(t._current_decay, dtype=float)
        space = self.single_observation_space
        self._observation_settings = ObservationSettings(t._reference_shape, t._phase_table, space.low, space.high,
                                                         n_state if t.observation_mode == "state" else 0, t._has_sensor_noise,
                                                         realism.noise_std.astype(float), plane.output_index)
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
        chunks = (n + CHUNK - 1) // CHUNK  # the kernel's per-chunk buffers (it allocates nothing: compiled without reference counts)
        self._scratch = (np.zeros((chunks, 2 * t.substeps + 1, N_STAGE_INPUTS)), np.zeros((chunks, n_state)), np.zeros((chunks, N_WORK, n_state)))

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
        nominal = self.template.nominal_plant
        for i, plant in enumerate(self._true_plants):
            if plant is None:  # built on first use after a reset (a plant costs more than the rest of a vehicle's reset)
                self._true_plants[i] = nominal.with_fins(nominal.fins.scaled(self._fin_scale[i]))
        return tuple(self._true_plants)

    @property
    def true_disturbances(self) -> tuple:
        """Each vehicle's disturbance draw or None (as the single env's `true_disturbance`)."""
        return tuple(None if values is None else DisturbanceDraw(*values.tolist()) for values in self._true_disturbances)

    @property
    def np_random_seed(self) -> tuple[int, ...]:
        """Each vehicle's seed, as SyncVectorEnv gives its envs' (`reset(seed=s)`: s + i; unseeded: the seed drawn for it)."""
        for i, rng in enumerate(self._rngs):
            if rng is None:  # as the single env's np_random_seed: a generator drawn on first use, kept for the next reset
                self._rngs[i], self._seeds[i] = seeding.np_random()
        return tuple(self._seeds)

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
        self._restart(np.flatnonzero(mask), seeds, options)
        every = np.arange(n)
        obs, info = np.empty((n,) + self.single_observation_space.shape, dtype=np.float32), np.empty((len(INFO_ROWS), n))
        self._observe(obs, every)
        self._start_info(info, every)
        return obs, self._infos(info, mask)

    def step(self, actions):
        obs, reward, terminated, truncated, info = self._step_rows(actions)
        return obs, reward, terminated, truncated, self._infos(info)

    def _step_rows(self, actions):
        """`step` with the info as its rows (stepping.INFO_ROWS, (rows, N)) instead of the dict: `_infos(rows)` right after
        gives the dict `step` returns. bauv_gym.sb3 builds it only for the control steps it reads (the dict is about a sixth
        of a 64-vehicle step's time)."""
        self._require_reset()
        return self._step_commands(self._checked(actions))

    def _require_reset(self) -> None:
        if self._needs_reset:
            raise RuntimeError("call reset() before step()")

    def _checked(self, actions) -> np.ndarray:
        """The actions as `_step_commands` takes them: (N,) float bias angles, checked (envs.checked_actions)."""
        return checked_actions(actions, self.num_envs, self.template.max_bias_angle)[:, 0]

    def _step_commands(self, commands: np.ndarray, hold: np.ndarray | None = None):
        """`_step_rows` from commands already checked (`_checked`): bauv_gym.sb3 checks an action repeat's once. `hold`
        ((N,) bool): vehicles the caller restarts itself (bauv_gym.sb3: an episode that ended within an action repeat);
        they are stepped as an autoresetting vehicle is, action ignored, but not drawn again (their generators are
        untouched), and their outputs mean nothing."""
        self._require_reset()
        t = self.template
        n = self.num_envs
        resetting = self._autoreset if hold is None else self._autoreset | hold
        k = self._step_index
        loads, column = self._stage_loads(k)
        B_table, D_table = self._linear_tables(k)
        reward, flags = np.empty(n), np.empty((2, n), dtype=bool)
        obs, info = np.empty((n,) + self.single_observation_space.shape, dtype=np.float32), np.empty((len(INFO_ROWS), n))
        # clipped actions, stage inputs, plant update (self._x in place), termination, reward, current, step count, observation,
        # info rows, all in one call (a terminated state is made finite; a vehicle that autoresets is reset below)
        self._step_kernel(
            self._x, commands, resetting, k, loads, column, self._end_inputs, *self._actuator, self._load_parameters, self._current,
            self._stage_settings, t._h, t._coefficients, t.model == "linear", self._A_d, B_table, D_table, t._envelope, self._target,
            t._reward_params, t.d_cg, self._observation_settings, self._sensor_bias, self._noise_or_none,
            self._current_mean, self._current_decay, self._clipped_actions, t.max_episode_steps, reward, flags, obs, info, *self._scratch,
        )
        self._clock += 1
        terminated, truncated = flags[TERMINATED], flags[TRUNCATED]
        if self._noise is not None:  # a new noise block, and the observation from it (an autoresetting vehicle draws its episode instead)
            refill = np.flatnonzero((self._step_index % NOISE_BLOCK_STEPS == 0) & ~resetting)
            if refill.size:
                self._refill_noise(refill)
                self._observe(obs, refill)
        drawn = resetting if hold is None else resetting & ~hold
        if drawn.any():
            indices = np.flatnonzero(drawn)
            self._reset_envs(indices, [None] * len(indices), {})
            reward[indices] = 0.0
            flags[:, indices] = False
            self._observe(obs, indices)
            self._start_info(info, indices)
        self._autoreset = terminated | truncated
        return obs, reward, terminated, truncated, info

    def close_extras(self, **kwargs: Any) -> None:
        self.template.close()

    # ----- helpers -------------------------------------------------------------
    def _restart(self, indices: np.ndarray, seeds: list[int | None], options: dict[str, Any]) -> None:
        """`reset` of vehicles `indices` (`seeds`: one per vehicle, all N) up to its observation and info, which `_observe` and
        `_start_info` give for the vehicles asked (bauv_gym.sb3 asks for the reset ones only)."""
        self._reset_envs(indices, [seeds[i] for i in indices], options)
        self._autoreset[indices] = False
        self._needs_reset = False

    def _reset_envs(self, indices: np.ndarray, seeds: list[int | None], options: dict[str, Any]) -> None:
        """Draw new episodes for `indices`, each from its own generator, in one batched call (the single env's reset draw,
        BAUVEnv._draw_episodes, on a realism.Generators of the vehicles' generators)."""
        t = self.template
        shift = self._clock % t._steps_per_fin_period if t._steps_per_fin_period else 0
        for i, seed in zip(indices, seeds):
            if seed is not None or self._rngs[i] is None:
                self._rngs[i], self._seeds[i] = seeding.np_random(seed)
        e = t._draw_episodes(Generators([self._rngs[i] for i in indices]), options)
        self._x[:, indices] = e.initial_state.T
        realism = e.realism
        if realism.disturbance is not None:
            values = draw_values(realism.disturbance, len(indices))  # (8, k): the load parameters (LOAD_FIELDS), then the current's mean and start
            self._load_parameters[:, indices] = values[: len(LOAD_FIELDS)]
            self._current_mean[indices], self._current[indices] = values[len(LOAD_FIELDS)], values[len(LOAD_FIELDS) + 1]
        self._sensor_bias[:, indices] = np.broadcast_to(realism.sensor_bias, e.initial_state.shape).T
        if realism.noise is not None:
            self._noise[indices] = realism.noise
        self._target[indices] = e.target
        scalar = e.fin_scale.ndim == 1
        self._fin_scale_values[indices] = e.fin_scale[:, None, None] if scalar else e.fin_scale
        self._scalar_fin_scales[indices] = scalar
        self._fin_scale_scalars[indices] = self._fin_scale_values[indices, 0, 0]
        for j, i in enumerate(indices):
            self._fin_scale[i] = e.fin_scale_of(j)
            self._true_plants[i] = None  # built when asked for (true_plants)
            self._true_disturbances[i] = None if realism.disturbance is None else values[:, j]
        self._fins_matrix[indices] = e.fins_matrix
        self._loads[:, indices] = np.roll(e.loads, shift, axis=1).swapaxes(0, 1)
        if t.model == "linear":
            hold, phase_tables = e.linear_tables
            self._A_d = hold.A_d  # the hull is not randomised: the same for every vehicle
            self._G_a[indices], self._G_b[indices] = hold.G_a, hold.G_b
            if phase_tables is not None:
                self._B_table[:, indices], self._D_table[:, indices] = (np.roll(table, shift, axis=1).swapaxes(0, 1) for table in phase_tables)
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
        return matmul(phi, self._fins_matrix)[None], 0  # = fin_load_table per vehicle

    def _linear_tables(self, step_index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(B_d, D_d) of model="linear", shape (P, N, n), this step's at the column _stage_loads gives."""
        t = self.template
        if t.model != "linear" or t._steps_per_fin_period is not None:
            return self._B_table, self._D_table
        phi = fourier_basis(t.nominal_plant.fin_omega, step_index * t.control_period)  # (N, 9)
        return matmul(self._G_b, phi[..., None])[None, ..., 0], matmul(self._G_a, phi[..., None])[None, ..., 0]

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

    def _observe(self, obs: np.ndarray, envs: np.ndarray) -> None:
        """obs[envs] = the observations of vehicles `envs` at their current step (task.write_observation on arrays, as the kernel)."""
        with np.errstate(over="ignore", invalid="ignore"):
            write_observation(obs, envs, self._x, self._sensor_bias, self._noise_or_none, self._step_index[envs], self._target[envs],
                              self._end_inputs[BIAS_ANGLE, envs], self._observation_settings)

    def _start_info(self, info: np.ndarray, envs: np.ndarray) -> None:
        """info[:, envs] = the info rows (stepping.INFO_ROWS) of vehicles `envs` just reset: beta = 0, the fin load of their
        first stage row, the disturbance load at t = 0 (as the single env's reset info)."""
        t = self.template
        load_force, load_moment = self._start_disturbance_load(envs)
        f_p, m_p = self._start_fin_loads(envs)
        step_info(info, envs, self._x, self._step_index[envs], self._target[envs], 0.0, 0.0, f_p, m_p, load_force, load_moment,
                  self._current[envs], t.control_period, t._reference_shape, t.spec_plane.output_index)

    def _start_disturbance_load(self, envs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The disturbance load at t = 0 (the reset info, as the single env's)."""
        loads = [disturbance_load(wave_sine(0.0, p[4], p[5]), *p[:4]) for p in (self._load_parameters[:, i].tolist() for i in envs)]
        return np.array([f for f, _ in loads], dtype=float).reshape(-1), np.array([m for _, m in loads], dtype=float).reshape(-1)

    def _refill_noise(self, envs) -> None:
        """A new block of normal draws, from its own generator, for each vehicle that used up its block."""
        self._noise[envs] = noise_block(Generators([self._rngs[i] for i in envs]), self._noise.shape[2])

    def _fin_scale_info(self) -> np.ndarray:
        """(N,) when every vehicle has a scalar fin scale, else (N, 9, 4) per-coefficient factors."""
        if self._scalar_fin_scales.all():
            return self._fin_scale_scalars.copy()
        return self._fin_scale_values.copy()

    def _infos(self, info: np.ndarray, mask: np.ndarray | None = None) -> dict[str, Any]:
        """The info dict from the info rows (stepping.INFO_ROWS, views of one array) and the per-episode values, with `_key` masks."""
        values = dict(zip(INFO_ROWS, info))
        values.update(fin_scale=self._fin_scale_info(), clipped_actions=self._clipped_actions.copy(), target=self._target.copy())
        mask = np.ones(self.num_envs, dtype=bool) if mask is None else mask
        masks = np.repeat(mask[None], len(values), axis=0)
        infos: dict[str, Any] = {}
        for (key, value), key_mask in zip(values.items(), masks):
            infos[key] = value
            infos[f"_{key}"] = key_mask
        return infos


def _is_seed(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 0


def fin_load_table_row(fins_matrix: np.ndarray, template: BAUVEnv, time: float) -> np.ndarray:
    """One row of fins.fin_load_table for a vehicle's true fin matrix."""
    return matmul(fourier_basis(template.nominal_plant.fin_omega, time), fins_matrix)


class BAUVDiveVectorEnv(BAUVVectorEnv):
    __doc__ = "N dive-plane vehicles stepped as arrays; see BAUVDiveEnv and the module docstring." + BAUVVectorEnv.__doc__
    single_env_class = BAUVDiveEnv


class BAUVYawVectorEnv(BAUVVectorEnv):
    __doc__ = "N yaw-plane vehicles stepped as arrays; see BAUVYawEnv and the module docstring." + BAUVVectorEnv.__doc__
    single_env_class = BAUVYawEnv
