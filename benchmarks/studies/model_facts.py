"""The figures of docs/model.md's "Consequences of the literal parameters" and of its realistic
preset's reasoning: the linearised plants' eigenvalues, transfer functions and zeros (sec. 2.1 /
2.3), the fin ripple at beta = 0 and the fin load's gain in beta (eq. 2.7, sec. 2.2), the depth
ripple the ripple causes, and the G_c reference's largest rate (sec. 4.6); and the plant figures
docs/controllers.md's design checks quote (ch. 3's C B and n_c zeros, ch. 6's d* and Sylvester
condition on the nominal sampled model; ch. 4's f_b harmonics and servoregulator design radii and time constants;
the disturbance of the realistic dive episode its MPC section names).

    python -m benchmarks.studies.model_facts
"""

from __future__ import annotations

import math

import control
import gymnasium as gym
import numpy as np

import bauv_gym  # noqa: F401  (registers the envs)
from bauv_gym.fins import fin_load_table
from bauv_gym.linearize import linear_model
from bauv_gym.params import DivePlant, YawPlant, dive_coefficients
from bauv_gym.references import CommandFilter, filtered_step


def _values(values, digits: int = 4) -> str:
    return ", ".join(f"{complex(v).real:+.{digits}g}" + (f"{complex(v).imag:+.3g}j" if abs(complex(v).imag) > 1e-9 else "")
                     for v in values)


def _transfer_function(model) -> str:
    sys = control.ss2tf(model.A, model.B[:, None], model.C[None, :], 0.0)
    num, den = (np.atleast_1d(np.squeeze(p)) for p in (sys.num[0][0], sys.den[0][0]))
    num = np.trim_zeros(np.where(np.abs(num) < 1e-9 * np.abs(num).max(), 0.0, num), "f")
    return f"num {np.array2string(num, precision=4)} / den {np.array2string(den, precision=4)}; zeros {_values(np.roots(num))}"


def linear_facts() -> list[str]:
    dive, yaw = DivePlant(), YawPlant()
    c = dive_coefficients(dive)
    lines = [f"dive (d_cg {dive.d_cg} m): z_G - z_B restoring moment z_GB W = {c.z_gb_weight:.3g} N m"]
    for name, plant in (("dive", dive), ("yaw (v, r, psi)", yaw)):
        model = linear_model(plant)
        lines.append(f"{name}: eigenvalues of A {_values(np.sort(np.linalg.eigvals(model.A).real))} 1/s")
        lines.append(f"{name}: beta -> output {_transfer_function(model)}")
    return lines


def fin_facts(fin_frequency: float = 8.0) -> list[str]:
    lines = []
    for name, plant in (("dive", DivePlant(fin_frequency=fin_frequency)), ("yaw", YawPlant(fin_frequency=fin_frequency))):
        fins = plant.fins
        t = np.linspace(0.0, 1.0 / fin_frequency, 2049)
        table = np.asarray(fin_load_table(fins, plant.fin_omega, t))
        ripple = -2.0 * table[:, 0]  # net force f_p = -2 phi.f_a at beta = 0 (sec. 2.2)
        force_gain = -2.0 * fins.f_b[0]  # d f_p / d beta of the fin mean
        moment_gain = 2.0 * (plant.d_cg * fins.f_b[0] + fins.m_b[0])  # d m_p / d beta
        lines.append(f"{name} (d_cg {plant.d_cg} m): net fin force at beta = 0 over a fin period: peak {np.abs(ripple).max():.1f} N, "
                     f"rms {np.sqrt(np.mean(ripple ** 2)):.1f} N; mean-load gain |d f_p / d beta| {abs(force_gain):.1f} N/rad, "
                     f"|d m_p / d beta| {abs(moment_gain):.3g} N m/rad")
    return lines


def depth_ripple(fin_frequency: float = 8.0, seconds: float = 10.0) -> str:
    """Largest |z - its one-fin-period moving mean| over the last half of `seconds` at beta = 0."""
    env = gym.make("BAUVDive-v0", fin_frequency=fin_frequency).unwrapped
    env.reset(seed=0, options={"target": 0.0, "fin_scale": 1.0})
    steps, per_period = int(round(seconds / env.control_period)), int(round(1.0 / (fin_frequency * env.control_period)))
    depth = []
    for _ in range(steps):
        env.step(np.zeros(1))
        depth.append(env.state[2])
    depth = np.array(depth)
    mean = np.convolve(depth, np.ones(per_period) / per_period, mode="same")
    half = slice(steps // 2, steps - per_period)
    return (f"dive at beta = 0, {fin_frequency:g} Hz, fin scale 1: depth ripple about its moving mean over {seconds / 2:g}-{seconds:g} s: "
            f"{np.abs(depth[half] - mean[half]).max() * 100:.2f} cm (peak)")


def reference_rate() -> str:
    residues, poles = CommandFilter().step_response_terms()
    t = np.linspace(0.0, 60.0, 600001)
    rate = np.gradient(np.real(filtered_step(t, residues, poles)), t).max()
    speed = DivePlant().env.forward_speed  # U
    rows = [f"G_c unit step: largest rate {rate:.4f} x set point per s"]
    for target in (2.0, 3.0, 10.0, 25.0):
        need = rate * target
        pitch = f"{math.degrees(math.asin(need / speed)):.0f} deg of pitch" if need < speed else "more than U"
        rows.append(f"  {target:g} m: {need:.3g} m/s = {need / speed:.2f} U ({pitch} with z_dot = -U sin(theta))")
    return "\n".join(rows)


def design_facts() -> list[str]:
    from baselines.adaptive_dive import arx_from_sampled, default_f_star_roots, solve_pole_placement
    from baselines.adaptive_yaw import DEFAULT_DESIGN
    from bauv_gym.linearize import sampled_model
    from bauv_gym.params import FINS_SEC_6_4

    yaw, lam = linear_model(YawPlant()), DEFAULT_DESIGN["lam"]
    output = np.array([0.0, 1.0, lam])  # y = r + lambda psi, eq. 3.4
    n_c = control.ss2tf(yaw.A, yaw.B[:, None], output[None, :], 0.0).num[0][0]
    arx = arx_from_sampled(sampled_model(DivePlant(fins=FINS_SEC_6_4, d_cg=0.02, fin_frequency=8.0)))
    stabilizer = solve_pole_placement(arx, np.poly(default_f_star_roots(arx)))
    return [f"ch. 3 (lambda = {lam}): C B = {output @ yaw.B:+.3g} rad/s^2 per rad; zeros of n_c {_values(np.roots(np.squeeze(n_c)))}",
            f"ch. 6 (nominal sampled model, 8 Hz, sec. 6.4 fins): d* = {arx.d_star:.2g}; cond(S) with the default F* = {stabilizer.condition:.2g}"]


def fin_gain_harmonics() -> str:
    """Amplitudes of the dive fin's f_b (per fin, per rad of beta) by harmonic: why the input gain changes sign (trap 1)."""
    f_b = np.asarray(DivePlant().fins.f_b)
    amplitudes = np.hypot(f_b[1::2], f_b[2::2])
    return (f"dive fins (sec. 3.3): f_b mean {f_b[0]:.1f} N/rad; harmonic amplitudes (1f, 2f, ...) "
            f"{', '.join(f'{a:.1f}' for a in amplitudes)} N/rad")


def servo_facts() -> list[str]:
    """Dive servoregulator design checks (ch. 4, digital at the env's rate): the k = 0 thesis design's fastest pole and
    the continuous k = 0 gain emulated at that rate, the continuous k = 2 LQR's fastest pole, and the k = 2 weights
    docs/controllers.md's trap 2 rejects."""
    from baselines.servo import THESIS_DESIGN, design_servo, periodic_loop_radius

    thesis, lines = THESIS_DESIGN["dive"], []
    for freq in (6.0, 8.0):
        base = gym.make("BAUVDive-v0", fin_frequency=freq).unwrapped
        plant, period = base.nominal_plant, base.control_period
        k0, k2 = (design_servo(plant, period, k, thesis["r"], thesis["q_plant"], thesis["q_internal"], thesis["b"]) for k in (0, 2))
        continuous = control.lqr(k2.A_aug, k2.B_aug.reshape(-1, 1), k2.Q, k2.r)[2]
        emulated = np.asarray(control.lqr(k0.A_aug, k0.B_aug.reshape(-1, 1), k0.Q, k0.r)[0]).ravel()  # continuous k = 0 gain
        emulated_radius = np.abs(np.linalg.eigvals(k0.Phi_aug - np.outer(k0.Gamma_aug, emulated))).max()
        at_125 = plant.with_fins(plant.fins.scaled(1.25))
        unstable = [periodic_loop_radius(at_125, period, design_servo(plant, period, 2, thesis["r"], 1.0, q, 0.5))
                    for q in (5e3, 1e4)]
        slowest = [-1.0 / (freq * math.log(max(periodic_loop_radius(plant.with_fins(plant.fins.scaled(c)), period,
                                                                      design_servo(plant, period, 2, r, 1.0, 3e3, 0.5))
                                               for c in (0.75, 1.0, 1.25)))) for r in (0.1, 1.0)]
        k0_slowest = -period / math.log(np.abs(k0.closed_loop_poles).max())  # |z| = exp(-T / tau)
        lines.append(f"servo dive {freq:g} Hz: k=0 thesis weights: fastest digital pole |z| = {np.abs(k0.closed_loop_poles).min():.2g}, "
                     f"slowest time constant {k0_slowest:.2f} s, "
                     f"the continuous gain on the ZOH design model: max |z| = {emulated_radius:.3g}; "
                     f"k=2 thesis weights, continuous LQR: fastest pole "
                     f"{continuous.real.min():.0f} rad/s; k=2 r=1e-4 at fin scale 1.25: Floquet radius {unstable[0]:.3g} "
                     f"(q_internal 5e3), {unstable[1]:.3g} (1e4); k=2 r=0.1 q_internal=3e3: slowest Floquet time constant "
                     f"{slowest[0]:.0f} s, r=1 q_internal=3e3: {slowest[1]:.0f} s (fin scales 0.75-1.25)")
    return lines


def realistic_draw() -> str:
    """The disturbance agents.tracks' first realistic dive episode draws (seed REALISTIC_SEED, the first realistic fin
    frequency, as benchmarks.studies.mpc_check builds it): the episode docs/controllers.md's MPC section names as still lost."""
    from agents.tracks import REALISTIC_FIN_FREQUENCIES, REALISTIC_SEED

    f = REALISTIC_FIN_FREQUENCIES[0]
    env = gym.make("BAUVDive-v0", observation="state", fin_frequency=f, episode_duration=60.0, realism="realistic").unwrapped
    env.reset(seed=REALISTIC_SEED)
    d = env.true_disturbance
    return (f"realistic dive, seed {REALISTIC_SEED}, {f:g} Hz: heave load F_0 {d.force:+.2f} N, wave amplitude A_F {d.wave_force:.2f} N, "
            f"pitch moment M_0 {d.moment:+.3f} N m, wave moment A_M {d.wave_moment:.3f} N m")


def main() -> None:
    for line in (*linear_facts(), *fin_facts(), depth_ripple(), reference_rate(), *design_facts(), fin_gain_harmonics(),
                 *servo_facts(), realistic_draw()):
        print(line)


if __name__ == "__main__":
    main()
