#!/usr/bin/env python3
"""Generate deploy/motions/teapot.motion: "I'm a little teapot" for Atlas v4.

Yamane et al. (Sec. V-C) track a motion-captured "I'm a little teapot" while
balancing. We have no capture, so this script writes a synthetic version of
it: a few key poses joined by minimum-jerk moves, resting at each key pose
and at both ends, sampled at 100 Hz for 12 s. The output is deterministic
(no randomness, fixed formatting), so re-running it reproduces the committed
file byte for byte:

    python3 scripts/make_teapot_motion.py            # writes deploy/motions/teapot.motion
    python3 scripts/make_teapot_motion.py --out F    # writes F

Like the paper (26 of 34 joints, no wrists, no neck) the file leaves out the
wrists (l/r_arm_wry, l/r_arm_wrx) and neck_ry: the tracker holds those at
their initial angle. The tracker also offsets every listed joint so the
reference starts at the robot's actual initial pose, so what matters on the
robot are the changes from the "stand" pose below.

Atlas v4 conventions (from the URDF, x forward, y left, z up; at q = 0 the
arms stretch out sideways):
  l_arm_shx < 0 lowers the left arm, r_arm_shx > 0 lowers the right arm;
  l_arm_elx > 0 / r_arm_elx < 0 bend the elbows; ely rotates the upper arm
  about its own axis (which way the elbow bends);
  back_bkx > 0 leans the upper torso to the robot's right (toward -y);
  leg_hpy < 0 flexes the hip (thigh forward), leg_kny > 0 bends the knee,
  and with level pelvis the foot stays level while hpy + kny + aky = 0.

Key poses (rad; joints not named keep their previous value):
  stand   the sim's initial stance (sim::atlas_crouched_stance), so that
          the offsets to the robot's initial pose (Yamane V-A) are ~0:
          arms hanging slightly out, elbows a little bent
            l_arm: shz 0, shx -1.3, ely 0.3, elx 0.3
            r_arm: shz 0, shx  1.3, ely 0.3, elx -0.3
          knees bent, feet level (hpy + kny + aky = 0)
            legs: hpz 0, hpx 0, hpy -0.35, kny 0.7, aky -0.35, akx 0
          torso upright: back_bkz = back_bky = back_bkx = 0
  handle  "here is my handle": left hand on the hip, the shoulder abducted
          (elbow out to the side and slightly back), the elbow bent so the
          forearm points in and down to the hip
            l_arm: shz 0.2, shx -0.9, ely 3.0, elx 1.9
  spout   "here is my spout": right arm out to the side a little below the
          shoulder, elbow bent, forearm up (and slightly forward)
            r_arm: shz 0, shx 0.25, ely 0.3, elx -1.4
  pour    "tip me over and pour me out": lean the torso toward the spout
          (the right) and bend both knees equally, feet kept level
            back_bkx 0.2
            legs (both): hpy -0.45, kny 0.9, aky -0.45

Timeline (s): 0-1 stand (rest), 1-3 -> handle, 3-5 -> spout, 5-6 hold,
6-8 -> pour, 8-9 hold, 9-11 -> stand, 11-12 stand (rest).

All values stay well inside the URDF joint limits (checked below and by
tests/unit/motion_file_test.cc against the URDF itself).
"""

import argparse
import os

RATE_HZ = 100
DURATION_S = 12.0

# Robot order of the listed joints (Atlas v4, minus wrists and neck).
JOINTS = [
    "back_bkz", "back_bky", "back_bkx",
    "l_arm_shz", "l_arm_shx", "l_arm_ely", "l_arm_elx",
    "r_arm_shz", "r_arm_shx", "r_arm_ely", "r_arm_elx",
    "l_leg_hpz", "l_leg_hpx", "l_leg_hpy", "l_leg_kny", "l_leg_aky", "l_leg_akx",
    "r_leg_hpz", "r_leg_hpx", "r_leg_hpy", "r_leg_kny", "r_leg_aky", "r_leg_akx",
]

# URDF limits (atlas_v4_free_pelvis.urdf), for a self-check only.
LIMITS = {
    "back_bkz": (-0.663225, 0.663225), "back_bky": (-0.219388, 0.538783),
    "back_bkx": (-0.523599, 0.523599),
    "l_arm_shz": (-1.5708, 0.785398), "l_arm_shx": (-1.5708, 1.5708),
    "l_arm_ely": (0.0, 3.14159), "l_arm_elx": (0.0, 2.35619),
    "r_arm_shz": (-0.785398, 1.5708), "r_arm_shx": (-1.5708, 1.5708),
    "r_arm_ely": (0.0, 3.14159), "r_arm_elx": (-2.35619, 0.0),
    "l_leg_hpz": (-0.174358, 0.786794), "l_leg_hpx": (-0.523599, 0.523599),
    "l_leg_hpy": (-1.61234, 0.65764), "l_leg_kny": (0.0, 2.35637),
    "l_leg_aky": (-1.0, 0.7), "l_leg_akx": (-0.8, 0.8),
    "r_leg_hpz": (-0.786794, 0.174358), "r_leg_hpx": (-0.523599, 0.523599),
    "r_leg_hpy": (-1.61234, 0.65764), "r_leg_kny": (0.0, 2.35637),
    "r_leg_aky": (-1.0, 0.7), "r_leg_akx": (-0.8, 0.8),
}


def legs(hpy, kny, aky):
    """Both legs, symmetric; hpy + kny + aky = 0 keeps the feet level."""
    assert abs(hpy + kny + aky) < 1e-12, "foot would not stay level"
    out = {}
    for s in ("l", "r"):
        out.update({s + "_leg_hpz": 0.0, s + "_leg_hpx": 0.0, s + "_leg_hpy": hpy,
                    s + "_leg_kny": kny, s + "_leg_aky": aky, s + "_leg_akx": 0.0})
    return out


# The sim's initial stance (sim::atlas_crouched_stance), so the offsets of
# Yamane V-A are ~0 and keep every joint inside its range.
STAND = {"back_bkz": 0.0, "back_bky": 0.0, "back_bkx": 0.0,
         "l_arm_shz": 0.0, "l_arm_shx": -1.3, "l_arm_ely": 0.3, "l_arm_elx": 0.3,
         "r_arm_shz": 0.0, "r_arm_shx": 1.3, "r_arm_ely": 0.3, "r_arm_elx": -0.3}
STAND.update(legs(-0.35, 0.7, -0.35))

HANDLE = dict(STAND, l_arm_shz=0.2, l_arm_shx=-0.9, l_arm_ely=3.0, l_arm_elx=1.9)
SPOUT = dict(HANDLE, r_arm_shz=0.0, r_arm_shx=0.25, r_arm_ely=0.3, r_arm_elx=-1.4)
POUR = dict(SPOUT, back_bkx=0.2)
POUR.update(legs(-0.45, 0.9, -0.45))

# (time at which the pose is reached, pose); consecutive equal poses = hold.
KEYS = [
    (0.0, STAND), (1.0, STAND),
    (3.0, HANDLE),
    (5.0, SPOUT), (6.0, SPOUT),
    (8.0, POUR), (9.0, POUR),
    (11.0, STAND), (12.0, STAND),
]


def min_jerk(s):
    """Minimum-jerk blend 10 s^3 - 15 s^4 + 6 s^5: rest (q', q'' = 0) at both ends."""
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def pose_at(t):
    for (t0, p0), (t1, p1) in zip(KEYS, KEYS[1:]):
        if t <= t1 + 1e-12:
            s = min(max((t - t0) / (t1 - t0), 0.0), 1.0)
            b = min_jerk(s)
            return [p0[j] + (p1[j] - p0[j]) * b for j in JOINTS]
    return [KEYS[-1][1][j] for j in JOINTS]


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(here, "..", "deploy", "motions", "teapot.motion"))
    args = ap.parse_args()

    for _, pose in KEYS:
        assert sorted(pose) == sorted(JOINTS)
        for j in JOINTS:
            lo, hi = LIMITS[j]
            # At least 0.1 rad from either limit.
            assert lo + 0.1 <= pose[j] <= hi - 0.1, (j, pose[j], lo, hi)

    n = int(round(DURATION_S * RATE_HZ)) + 1
    lines = [
        "skinwbc-motion 1",
        "# Generated by scripts/make_teapot_motion.py; do not edit by hand.",
        "description: I'm a little teapot (synthetic): handle, spout, tip over and pour, back;"
        " minimum-jerk between key poses, at rest at both ends",
        "units: rad",
        "joints: " + " ".join(JOINTS),
        "sample_rate: %d" % RATE_HZ,
        "data",
    ]
    for i in range(n):
        q = pose_at(i / RATE_HZ)
        # "%.6f" of -0.0 prints "-0.000000"; normalise for a stable file.
        lines.append(" ".join(("%.6f" % v).replace("-0.000000", "0.000000") for v in q))
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w", encoding="ascii", newline="\n") as f:
        f.write("\n".join(lines) + "\n")
    print("wrote %s: %d joints, %d samples at %d Hz (%.1f s)" %
          (args.out, len(JOINTS), n, RATE_HZ, (n - 1) / RATE_HZ))


if __name__ == "__main__":
    main()
