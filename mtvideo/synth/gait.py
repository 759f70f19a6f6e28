"""Walking gait and standing poses as joint angles, driven by walking speed.

The gait is a phase oscillator: stride length grows with the square root of speed (about 0.84 body
heights at 1.35 m/s), so the stride frequency is ``speed / stride``. Hip flexion swings as
``A_hip sin(phase)``; the knee flexes during swing (``cos(phase) > 0``); each arm swings opposite
to its leg. Amplitudes scale with speed, so a stopping person settles into a standing pose with a
per-person random arm posture (hanging, hands in front, phone held up). The phase gets a small
random jitter per step because the cadence of real walkers varies.
"""

from __future__ import annotations

import numpy as np

from mtvideo.synth.skeleton import Bodies, JointAngles

REFERENCE_SPEED = 1.35  # m/s of a typical adult walk
STRIDE_AT_REFERENCE = 0.84  # stride length (two steps) in body heights at REFERENCE_SPEED


def joint_angles(
    rng: np.random.Generator, bodies: Bodies, speed: np.ndarray, dt: float
) -> JointAngles:
    """Joint angles (see :class:`JointAngles`) for speeds (N, T) in m/s sampled every ``dt`` s."""
    n, t = speed.shape
    h = bodies.height[:, None]
    v = np.clip(speed, 0.0, 2.5)
    stride = STRIDE_AT_REFERENCE * h * np.sqrt(np.maximum(v, 0.05) / REFERENCE_SPEED)
    freq = v / stride  # strides per second
    dphi = 2 * np.pi * freq * dt + rng.normal(0.0, 0.3, (n, t)) * (v > 0.2)
    phase = rng.uniform(0, 2 * np.pi, (n, 1)) + np.concatenate(
        [np.zeros((n, 1)), np.cumsum(dphi[:, :-1], axis=1)], axis=1
    )
    phase = np.stack([phase, phase + np.pi], -1)  # left, right (N, T, 2)
    amp = np.clip(v / REFERENCE_SPEED, 0.0, 1.2)[..., None]  # (N, T, 1)
    walk_amp = rng.uniform(0.85, 1.15, (n, 1, 1))  # personal style

    # standing posture (per person, both sides)
    stance = rng.normal(0.0, np.deg2rad(4.0), (n, 1, 2))
    arm_rest = rng.normal(0.0, np.deg2rad(5.0), (n, 1, 2))
    elbow_rest = rng.uniform(np.deg2rad(5), np.deg2rad(35), (n, 1, 2))
    phone = rng.random((n, 1, 1)) < 0.12  # one or both hands up in front (phone, cup, bag)
    phone_side = rng.random((n, 1, 2)) < np.array([0.5, 1.0])
    hold = phone & phone_side
    arm_rest = np.where(hold, np.deg2rad(rng.uniform(10, 35, (n, 1, 2))), arm_rest)
    elbow_rest = np.where(hold, np.deg2rad(rng.uniform(70, 110, (n, 1, 2))), elbow_rest)

    a = amp * walk_amp
    s, c = np.sin(phase), np.cos(phase)
    hip = np.deg2rad(20.0) * a * s + stance * (1 - np.minimum(a, 1))
    knee = np.deg2rad(4.0) + np.deg2rad(55.0) * a * np.maximum(c, 0.0) ** 1.5
    free = ~hold  # held arms do not swing
    shoulder = arm_rest - np.deg2rad(18.0) * a * s * free
    elbow = elbow_rest + np.deg2rad(18.0) * a * np.maximum(-s, 0.0) * free
    jitter = np.deg2rad(2.0)
    hip = hip + rng.normal(0, jitter, hip.shape)
    knee = np.maximum(knee + rng.normal(0, jitter, knee.shape), 0.0)
    shoulder = shoulder + rng.normal(0, jitter, shoulder.shape)
    elbow = np.maximum(elbow + rng.normal(0, jitter, elbow.shape), 0.0)
    abduction = rng.uniform(np.deg2rad(4), np.deg2rad(12), (n, 2))
    lean = np.deg2rad(2.0) + np.deg2rad(3.0) * amp[..., 0] + rng.normal(0, np.deg2rad(1.5), (n, 1))
    head_yaw = rng.normal(0.0, np.deg2rad(12.0), (n, 1)) + rng.normal(0, np.deg2rad(8), (n, t))
    return JointAngles(
        hip=hip,
        knee=knee,
        shoulder=shoulder,
        elbow=elbow,
        abduction=abduction,
        lean=lean,
        head_yaw=head_yaw,
    )
