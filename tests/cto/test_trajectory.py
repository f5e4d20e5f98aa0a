from types import SimpleNamespace

import numpy as np

from bench.cto.trajectory import Parametrisation, knots_to_actions, objective


def test_parametrisation_sizes():
    par = Parametrisation()
    assert (par.horizon_steps, par.knot_steps, par.n_knots, par.dim) == (120, 5, 25, 100)


def test_zero_keyframes_are_the_standing_pose():
    par = Parametrisation(10, 5)
    a = knots_to_actions(np.zeros(par.dim), par)
    assert a.shape == (10, 12) and np.all(a == 0.0)


def test_interpolation_symmetry_and_clipping():
    par = Parametrisation(10, 5)  # knots at steps 0, 5, 10
    kn = np.zeros((par.n_knots, 4))
    kn[1] = [0.5, -0.5, 2.0, 0.2]  # rear hip 2.0 is clipped to 1
    a = knots_to_actions(kn.ravel(), par)
    # step 2 is 2/5 of the way from knot 0 to knot 1
    assert np.isclose(a[2, 1], 0.2) and np.isclose(a[2, 2], -0.2)
    assert np.isclose(a[5, 1], 0.5) and a[5, 7] == 1.0 and np.isclose(a[5, 8], 0.2)
    assert np.array_equal(a[:, 0:3], a[:, 3:6]) and np.array_equal(a[:, 6:9], a[:, 9:12])  # left = right
    assert np.all(a[:, 0::3] == 0.0)  # abduction 0
    batch = knots_to_actions(np.stack([kn.ravel(), -kn.ravel()]), par)
    assert batch.shape == (2, 10, 12) and np.array_equal(batch[0], a)


def test_objective_formula():
    res = SimpleNamespace(returns=np.array([10.0, 10.0, 10.0]), is_success=np.array([True, False, True]),
                          terminated=np.array([[False, True], [False, True], [False, False]]))
    # success: -(10 + 100); terminated before success: -(10 - 30); success then terminated: not penalised
    assert np.allclose(objective(res), [-110.0, 20.0, -110.0])


def test_phase_gait_delays_the_left_legs():
    par, sym = Parametrisation(20, 5, "phase"), Parametrisation(20, 5)
    assert par.dim == sym.dim + 1 and par.to_dict()["gait"] == "phase" and "gait" not in sym.to_dict()
    p = np.append(0.3 * np.random.default_rng(0).standard_normal(sym.dim), 0.0)
    assert np.array_equal(knots_to_actions(p, par), knots_to_actions(p[:-1], sym))  # phase 0 = symmetric
    p[-1] = 1.0  # one knot = 5 control steps
    a = knots_to_actions(p, par)
    for right, left in ((1, 4), (2, 5), (7, 10), (8, 11)):  # FR/FL and RR/RL hip, knee
        assert np.allclose(a[5:, left], a[:-5, right], atol=1e-12) and np.all(a[:5, left] == a[0, right])
    assert not np.array_equal(a[:, 1], a[:, 4])
