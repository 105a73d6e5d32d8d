"""The FMU's clutch and latched stop through fmpy: clutch.engaged holds the arm and re-engages without a jump,
stop latches until stop_reset, clutch.state says which."""

import numpy as np

from fmu_helpers import initialized, set_values, vr

H = 0.01
ARM_Q = [f"arm.q[{j}]" for j in range(1, 8)]


def arm_vrs():
    return [vr(n) for n in ARM_Q]


def run(s, k0, n):
    """Steps k0 .. k0+n-1, the hand moving along the operator's y at 0.2 m/s; the arm and the clutch state."""
    rows, states = [], []
    for k in range(k0, k0 + n):
        t = k * H
        set_values(s, {"tracker.position[1]": 0.35, "tracker.position[2]": -0.15 + 0.2 * t, "tracker.position[3]": -0.3})
        s.doStep(t, H)  # fmpy raises on an error
        rows.append(s.getReal(arm_vrs()))
        states.append(s.getInteger([vr("clutch.state")])[0])
    return np.array(rows), states


def spread(rows):
    return float(np.max(np.abs(rows - rows[0])))


def slave():
    return initialized("clutch", stop=10.0, parameters={"glove.kind": "fingertips", "calibration.mode": "nominal"})


def test_disengage_holds_and_reengage_continues_from_where_the_arm_stands():
    s = slave()
    moving, states = run(s, 0, 100)
    assert set(states) == {0}
    assert spread(moving[50:]) > 1e-3
    set_values(s, {"clutch.engaged": False})
    held, states = run(s, 100, 100)
    assert set(states) == {1}
    assert spread(held[50:]) < 1e-12
    set_values(s, {"clutch.engaged": True})
    resumed, states = run(s, 200, 20)
    assert set(states) == {0}
    # The hand is 20 cm from where the arm stopped: re-anchored, the arm moves on at the hand's pace, not towards
    # it. Joint by joint, at most what it did in 200 ms of tracking before the disengage (plus 10 %).
    before = np.max(np.abs(moving[80] - moving[99]))
    assert np.max(np.abs(resumed[19] - held[99])) <= 1.1 * before + 1e-3


def test_the_stop_latches_until_stop_reset():
    s = slave()
    run(s, 0, 60)
    set_values(s, {"stop": True})
    stopped, states = run(s, 60, 50)
    assert set(states) == {2}
    set_values(s, {"stop": False, "clutch.engaged": True})
    still, states = run(s, 110, 50)
    assert set(states) == {2}, "stop back to false and an engage do not release it"
    assert spread(np.vstack([stopped[30:], still])) < 1e-12
    set_values(s, {"stop_reset": True, "clutch.engaged": False})
    _, states = run(s, 160, 5)
    assert set(states) == {1}, "released into disengaged"
    set_values(s, {"stop_reset": False, "clutch.engaged": True})
    _, states = run(s, 165, 5)
    assert set(states) == {0}
