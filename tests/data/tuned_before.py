"""Classical designs tuned on the validation split, written by benchmarks.tune_classical
(`RUNS`: each command with its date, commit and time, and the rows it wrote; `SOURCE`: each key's run):

    python -m benchmarks.tune_classical --num-cpus 2 --out results/tune_classical.json --write-module
        (2026-12-13 08:29 UTC, 2020 s): servo k=0, servo k=2, adaptive-yaw, adaptive-dive
    python -m benchmarks.tune_classical --rows mpc --workers 1 --num-cpus 1 --out results/tune_mpc.json --write-module
        (2026-12-13 11:02 UTC, 1476 s): mpc

Keys: (benchmark row, plane, track); values: the design arguments of the row's controller
(`ROW_CONTROLLER`), to pass as `make_controller(ROW_CONTROLLER[row], env, **design)`.
`VALIDATION`: each winner's mean return, reached-5 % and failure fractions on the validation
episodes it was chosen on (agents/splits.py seeds, disjoint from every benchmark track), the
package default's mean return on the same episodes, the episodes the search spent and (runs since
the MPC row) the control steps it simulated. The defaults of every controller stay the
thesis-faithful ones; these are opt-in rows.
"""

ROW_CONTROLLER = {'servo k=0': 'servo', 'servo k=2': 'servo', 'adaptive-yaw': 'adaptive-yaw', 'adaptive-dive': 'adaptive-dive', 'mpc': 'mpc'}

RUNS = [('python -m benchmarks.tune_classical --num-cpus 2 --out results/tune_classical.json --write-module', '2026-12-13 08:29 UTC, git 462967e, 2020 s'), ('python -m benchmarks.tune_classical --rows mpc --workers 1 --num-cpus 1 --out results/tune_mpc.json --write-module', '2026-12-13 11:02 UTC, git 3eeb059, 1476 s')]

TUNED = {
    ('servo k=0', 'dive', 'nominal'): {'k': 0, 'r': 36.47249586399448, 'q_plant': 2.520723059541102, 'q_internal': 33920.51796467642},
    ('servo k=0', 'dive', 'realistic'): {'k': 0, 'r': 29.432770094919547, 'q_plant': 0.009615886841053406, 'q_internal': 102.0209379824271, 'anti_windup': True, 'anti_windup_gain': 0.08449132280298774},
    ('servo k=0', 'yaw', 'nominal'): {'k': 0, 'r': 0.0007537357896228373, 'q_plant': 0.001, 'q_internal': 12715.673354233932, 'anti_windup': True, 'anti_windup_gain': 0.03428874512725859},
    ('servo k=0', 'yaw', 'realistic'): {'k': 0, 'r': 0.2125969874129473, 'q_plant': 0.02096023495953567, 'q_internal': 408.6593598350269},
    ('servo k=2', 'dive', 'nominal'): {'k': 2, 'r': 18.73163569685566, 'q_plant': 0.26323838978265707, 'q_internal': 36514.2474940945},
    ('servo k=2', 'dive', 'realistic'): {'k': 2, 'r': 4.198049939009832, 'q_plant': 0.001, 'q_internal': 10.35558821541451, 'anti_windup': True, 'anti_windup_gain': 0.07706836314720279},
    ('servo k=2', 'yaw', 'nominal'): {'k': 2, 'r': 0.0039378691854245395, 'q_plant': 0.008138921620619225, 'q_internal': 859975.109454868, 'anti_windup': True, 'anti_windup_gain': 0.03},
    ('servo k=2', 'yaw', 'realistic'): {'k': 2, 'r': 83.07745399034567, 'q_plant': 0.0014546490984072033, 'q_internal': 167818.8718456474, 'anti_windup': True, 'anti_windup_gain': 0.14716656768239963},
    ('adaptive-yaw', 'yaw', 'nominal'): {'lam': 0.0327086962552766, 'mu': 8.799187864626525, 'k_hat0': 2.9490690075926307, 'gamma': 0.1},
    ('adaptive-yaw', 'yaw', 'realistic'): {'lam': 0.7277934177245344, 'mu': 3.014536470645436, 'k_hat0': 2.7772158700978085, 'gamma': 0.3174490361731542},
    ('adaptive-dive', 'dive', 'nominal'): {},
    ('adaptive-dive', 'dive', 'realistic'): {'gamma_scale': 0.0001, 'k0': 0.01, 'slow_root': 0.995, 'fast_root': 0.9299916677709198},
    ('mpc', 'dive', 'nominal'): {},
    ('mpc', 'dive', 'realistic'): {'horizon_periods': 5, 'effort_scale': 0.11777761060041911, 'observer_gain': 0.09554148954767287, 'rate_weight': 40.43350004925351, 'state_weight': 0.02034731508752473},
    ('mpc', 'yaw', 'nominal'): {'horizon_periods': 6, 'effort_scale': 0.9816192925458762, 'observer_gain': 0.18785213756999097},
    ('mpc', 'yaw', 'realistic'): {'horizon_periods': 4, 'effort_scale': 15.84261943968262, 'observer_gain': 0.015356947535960265, 'rate_weight': 100.0, 'state_weight': 0.4259763200326905},
}

VALIDATION = {
    ('servo k=0', 'dive', 'nominal'): {'return': -6.715, 'reached_5pct': 0.938, 'failed': 0, 'episodes': 48, 'default_return': -20.94, 'spent': 636},
    ('servo k=0', 'dive', 'realistic'): {'return': -137.3, 'reached_5pct': 0.292, 'failed': 0.0208, 'episodes': 48, 'default_return': -5620, 'spent': 636},
    ('servo k=0', 'yaw', 'nominal'): {'return': -0.1934, 'reached_5pct': 1, 'failed': 0, 'episodes': 48, 'default_return': -43.35, 'spent': 636},
    ('servo k=0', 'yaw', 'realistic'): {'return': -2.052, 'reached_5pct': 0.75, 'failed': 0, 'episodes': 48, 'default_return': -129.6, 'spent': 636},
    ('servo k=2', 'dive', 'nominal'): {'return': -6.492, 'reached_5pct': 1, 'failed': 0, 'episodes': 48, 'default_return': -9.332, 'spent': 636},
    ('servo k=2', 'dive', 'realistic'): {'return': -13.98, 'reached_5pct': 0.625, 'failed': 0, 'episodes': 48, 'default_return': -5969, 'spent': 636},
    ('servo k=2', 'yaw', 'nominal'): {'return': -0.1687, 'reached_5pct': 1, 'failed': 0, 'episodes': 48, 'default_return': -0.37, 'spent': 636},
    ('servo k=2', 'yaw', 'realistic'): {'return': -1.844, 'reached_5pct': 0.75, 'failed': 0, 'episodes': 48, 'default_return': -5904, 'spent': 636},
    ('adaptive-yaw', 'yaw', 'nominal'): {'return': -0.02722, 'reached_5pct': 1, 'failed': 0, 'episodes': 48, 'default_return': -565.6, 'spent': 636},
    ('adaptive-yaw', 'yaw', 'realistic'): {'return': -0.6645, 'reached_5pct': 0.833, 'failed': 0, 'episodes': 48, 'default_return': -5890, 'spent': 636},
    ('adaptive-dive', 'dive', 'nominal'): {'return': -153.1, 'reached_5pct': 0.583, 'failed': 0, 'episodes': 48, 'default_return': -153.1, 'spent': 636},
    ('adaptive-dive', 'dive', 'realistic'): {'return': -5713, 'reached_5pct': 0, 'failed': 1, 'episodes': 48, 'default_return': -5841, 'spent': 636},
    ('mpc', 'dive', 'nominal'): {'return': -0.0268, 'reached_5pct': 1, 'failed': 0, 'episodes': 12, 'default_return': -0.0268, 'spent': 108, 'control_steps': 725760},
    ('mpc', 'dive', 'realistic'): {'return': -6.138, 'reached_5pct': 0.667, 'failed': 0, 'episodes': 12, 'default_return': -9.286, 'spent': 108, 'control_steps': 725760},
    ('mpc', 'yaw', 'nominal'): {'return': -0.01196, 'reached_5pct': 1, 'failed': 0, 'episodes': 12, 'default_return': -0.01197, 'spent': 108, 'control_steps': 725760},
    ('mpc', 'yaw', 'realistic'): {'return': -0.699, 'reached_5pct': 0.667, 'failed': 0, 'episodes': 12, 'default_return': -8.607, 'spent': 108, 'control_steps': 725760},
}

SOURCE = {
    ('servo k=0', 'dive', 'nominal'): 0,
    ('servo k=0', 'dive', 'realistic'): 0,
    ('servo k=0', 'yaw', 'nominal'): 0,
    ('servo k=0', 'yaw', 'realistic'): 0,
    ('servo k=2', 'dive', 'nominal'): 0,
    ('servo k=2', 'dive', 'realistic'): 0,
    ('servo k=2', 'yaw', 'nominal'): 0,
    ('servo k=2', 'yaw', 'realistic'): 0,
    ('adaptive-yaw', 'yaw', 'nominal'): 0,
    ('adaptive-yaw', 'yaw', 'realistic'): 0,
    ('adaptive-dive', 'dive', 'nominal'): 0,
    ('adaptive-dive', 'dive', 'realistic'): 0,
    ('mpc', 'dive', 'nominal'): 1,
    ('mpc', 'dive', 'realistic'): 1,
    ('mpc', 'yaw', 'nominal'): 1,
    ('mpc', 'yaw', 'realistic'): 1,
}


def tuned_design(row: str, plane: str, track: str) -> dict:
    """The tuned design of a benchmark row on a plane and track; KeyError naming what exists otherwise."""
    key = (row, plane, track)
    if key not in TUNED:
        raise KeyError(f"no tuned design for {key}; tuned: {sorted(TUNED)}")
    return dict(TUNED[key])
