#!/usr/bin/env python3
"""The inertia term's stability margin on a linearised single joint.

One joint of apparent inertia M (the dragged joint's H_jj + Jm r^2), the
operator's hand a spring-damper (k, c) toward a fixed target with, as a
third argument, the inertia of the operator's own arm about the joint
(m_h, kg*m^2: it rides on the joint, the controller does not know of it,
and the momentum observer sees it as external torque; the simulator's hand
has none), no friction,
the 10 kHz loop: the motors deliver last tick's command, the estimator
(kinematic, or the model's: zfd_control's estimator.rs, same equations) and
the momentum observer (gain K) run on the exact angle and the delivered
torque, and the compensator commands u = ki M qdd_hat.

The loop is broken at the command: a sine u_in drives the plant, the
controller's u_out = ki M qdd_hat is measured, and T(jw) = u_out / u_in is
the loop's return ratio (positive feedback: the critical point is +1). T is
ki times T1; the loop is stable at ki if the Nyquist curve of ki T1 does
not encircle +1. Printed per estimator: the critical gain ki_crit (where
T1 crosses the positive real axis: 1 / T1 there) and, at the loop's gain,
the phase margin (|arg T| where |T| = 1; none if |T| < 1 everywhere).
Then the closed loop's answer to a 1 mrad step of the target for a few ki:
what is left of the oscillation after 2 s.

    python3 tools/inertia_margin.py [M] [ki] [m_h]

Defaults: the paper arm's joint 2 (M = 1.11 kg*m^2; drag-j2's hand
k = 300 N*m/rad, c = 20 N*m*s/rad), ki = 0.6, m_h = 0 (the simulator's
massless hand). Pure Python, a few seconds.
"""

import cmath
import math
import sys

DT = 1e-4
K_OBS = 250.0


class Estimator:
    def __init__(self, model, f_hz, vs=0.0):
        self.model, self.wo, self.vs = model, 2 * math.pi * f_hz, vs
        self.q = self.qd = self.w = 0.0
        self.ar = 0.0

    def step(self, q_meas, tau, m):
        wo = self.wo
        l1, l2, l3 = 3 * wo, 3 * wo * wo, wo ** 3
        if not self.model:
            e = q_meas - self.q
            self.q += DT * (self.qd + l1 * e)
            self.qd += DT * (self.w + l2 * e)
            self.w += DT * l3 * e
            return self.w
        a0 = tau / m
        acc = a0 + self.w
        q_pred = self.q + DT * self.qd + 0.5 * DT * DT * acc
        e = q_meas - q_pred
        self.q = q_pred + DT * l1 * e
        self.qd += DT * (acc + l2 * e)
        self.w += DT * l3 * e
        return a0 + self.ar


def return_ratio(model, f_hz, m, k, c, w_in, mh=0.0, cycles=12):
    """T1(j w_in) = (u_out / ki) / u_in, from the steady state."""
    est = Estimator(model, 60.0 if model else 40.0)
    q = qd = 0.0
    p0 = None
    integ = r = 0.0
    tau_prev = 0.0
    period = 2 * math.pi / w_in
    n_settle = int(max(2.0, 6 * period) / DT)
    n_meas = int(cycles * period / DT)
    acc_in = acc_out = 0j
    for i in range(n_settle + n_meas):
        t = i * DT
        u_in = math.sin(w_in * t)
        delivered = tau_prev  # the motors deliver last tick's command
        qdd_hat = est.step(q, delivered, m)
        # momentum observer on the estimate's velocity and delivered torque
        p = m * est.qd
        if p0 is None:
            p0 = p
        integ += DT * (delivered + r)
        r = K_OBS * (p - p0 - integ)
        est.ar = r / m
        u_out = m * qdd_hat  # / ki
        if i >= n_settle:
            ph = cmath.exp(-1j * w_in * t)
            acc_in += u_in * ph
            acc_out += u_out * ph
        # plant: the command is the injected one (the loop is open)
        tau_prev = u_in
        hand = -k * q - c * qd
        qd += DT * (u_in + hand) / (m + mh)
        q += DT * qd
    return acc_out / acc_in


def margins(model, m, k, c, ki, mh=0.0):
    freqs = [0.5 * 1.25 ** i for i in range(40)]  # 0.5 Hz .. 3.6 kHz
    t1 = [(f, return_ratio(model, f, m, k, c, 2 * math.pi * f, mh)) for f in freqs]
    ki_crit = math.inf
    for (f0, a), (f1, b) in zip(t1, t1[1:]):
        # a crossing of the positive real axis between two frequencies
        if a.imag * b.imag <= 0 and (a.real > 0 or b.real > 0):
            x = a.real + (b.real - a.real) * (a.imag / (a.imag - b.imag) if a.imag != b.imag else 0)
            if x > 0:
                ki_crit = min(ki_crit, 1.0 / x)
    pm = None
    for (f0, a), (f1, b) in zip(t1, t1[1:]):
        if (abs(ki * a) - 1) * (abs(ki * b) - 1) <= 0:
            ph = abs(math.degrees(cmath.phase(a)))
            pm = ph if pm is None else min(pm, ph)
    return ki_crit, pm, t1


def step_response(model, ki, m, k, c, mh=0.0, t_end=3.0):
    """The closed loop's answer to a 1 mrad step of the hand's target: the
    largest |qd| over its last third [rad/s] (what is left of the
    oscillation; grows without bound past ki_crit)."""
    est = Estimator(model, 60.0 if model else 40.0)
    q = qd = 0.0
    p0 = None
    integ = r = 0.0
    tau_prev = 0.0
    left = 0.0
    n = int(t_end / DT)
    for i in range(n):
        delivered = tau_prev
        qdd_hat = est.step(q, delivered, m)
        p = m * est.qd
        if p0 is None:
            p0 = p
        integ += DT * (delivered + r)
        r = K_OBS * (p - p0 - integ)
        est.ar = r / m
        tau_prev = ki * m * qdd_hat
        hand = k * (1e-3 - q) - c * qd
        qd += DT * (tau_prev + hand) / (m + mh)
        q += DT * qd
        if not math.isfinite(qd):
            return math.inf
        if i > 2 * n // 3:
            left = max(left, abs(qd))
    return left


def main():
    m = float(sys.argv[1]) if len(sys.argv) > 1 else 1.1107
    ki = float(sys.argv[2]) if len(sys.argv) > 2 else 0.6
    mh = float(sys.argv[3]) if len(sys.argv) > 3 else 0.0
    if not (m > 0 and ki >= 0 and mh >= 0 and math.isfinite(m + ki + mh)):
        sys.exit("inertia_margin: M must be > 0, ki and m_h >= 0")
    k, c = 300.0, 20.0
    print(f"M = {m} kg*m^2, hand k = {k} N*m/rad, c = {c} N*m*s/rad, "
          f"hand inertia m_h = {mh} kg*m^2, ki = {ki}")
    for model in (False, True):
        ki_crit, pm, _ = margins(model, m, k, c, ki, mh)
        name = "model" if model else "kinematic"
        if ki >= ki_crit:
            pm_s = f"none: unstable at ki = {ki} (past the critical gain)"
        else:
            pm_s = "none needed (|T| < 1 everywhere)" if pm is None else f"{pm:.1f} deg"
        print(f"{name:>9}: critical ki {ki_crit:.3f}, phase margin at ki = {ki}: {pm_s}")
        left = [(g, step_response(model, g, m, k, c, mh)) for g in (0.6, 0.8, 0.9, 0.95, 1.0)]
        print("           1 mrad step, largest |qd| in 2-3 s [rad/s]: "
              + ", ".join(f"ki {g}: {v:.1e}" for g, v in left))


if __name__ == "__main__":
    main()
