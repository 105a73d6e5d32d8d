"""At rest it stops, and where it stops does not depend on the communication step (issue 15): the FMU held at
constant inputs comes to one rest configuration with steps of 1, 2 and 10 ms.

Tolerance between the rests, 1e-6 rad (the issue's bound; measured in core: bit for bit). The arm rests exactly
at the fitted calibration's reference configuration (the held hand is the calibration's reference pose, and the IK
answer seeded there stays put at a still target). That configuration is a numeric search from the mean of the
first 0.1 s of poses: 101, 51 or 11 copies of one pose. Their plain mean differed in the last bits, and the search
amplified that into rests up to 2.3e-2 rad apart (core, `ik::tests::
the_control_loop_rests_where_it_rests_whatever_the_input_rate`; the issue saw 4.8e-4 rad, arm.q[4] 1.60256 against
1.60208); the mean is now exact for identical poses. No joint may move more than 1e-9 rad over the last 0.1 s of 4 s."""

import pytest

from fmu_helpers import initialized, set_values, vr

ARM_Q = [f"arm.q[{j}]" for j in range(1, 8)]
STEPS_S = (0.001, 0.002, 0.01)
DURATION_S = 4.0
TOL_RAD = 1e-6
STILL_RAD = 1e-9


def rest(h, inputs):
    """The arm's joints after DURATION_S of constant inputs with communication step h, and the largest joint
    change over the last 0.1 s."""
    s = initialized(f"rest-{h}", stop=DURATION_S + 1.0)
    arm = [vr(n) for n in ARM_Q]
    n = round(DURATION_S / h)
    tail = round(0.1 / h)
    set_values(s, inputs)
    moved = 0.0
    previous = None
    for k in range(n):
        s.doStep(k * h, h)  # fmpy raises on an error
        if k >= n - tail:
            q = s.getReal(arm)
            if previous is not None:
                moved = max([moved] + [abs(a - b) for a, b in zip(q, previous)])
            previous = q
    q = s.getReal(arm)
    residual = s.getReal([vr("ik.position_residual")])[0]
    s.terminate()
    s.freeInstance()
    return q, moved, residual


@pytest.mark.parametrize(
    "inputs",
    [
        {"tracker.position[1]": 0.45, "tracker.position[2]": 0.1, "tracker.position[3]": -0.3},
        {"tracker.position[1]": 0.35, "tracker.position[2]": 0.15, "tracker.position[3]": -0.3},
    ],
    ids=["ahead", "inward"],
)
def test_the_rest_does_not_depend_on_the_communication_step(inputs):
    rests = {h: rest(h, inputs) for h in STEPS_S}
    for h, (q, moved, residual) in rests.items():
        assert moved <= STILL_RAD, f"h = {h} s: still moving {moved} rad in the last 0.1 s"
        assert residual < 1e-5, f"h = {h} s: the tool is {residual} m from the hand's target"
    q0 = rests[STEPS_S[0]][0]
    for h in STEPS_S[1:]:
        d = max(abs(a - b) for a, b in zip(rests[h][0], q0))
        assert d <= TOL_RAD, f"h = {h} s rests {d} rad from h = {STEPS_S[0]} s: {rests[h][0]} vs {q0}"
