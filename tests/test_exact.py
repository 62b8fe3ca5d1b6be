"""The compiled exact objective against a 40-digit Lyapunov solution, python-control and
central differences; its refusals."""
import mpmath
import numpy as np
import pytest

from isdref import _exact, linear, quartercar, registry
from isdref.errors import NumericalError
from isdref.road import Road

ROADS = (Road(), Road(kind="white-velocity", speed=25.0, gq=5e-5))


def _reference_rms(A, B, C, digits=40):
    """sqrt(diag(C P C^T)) with A P + P A^T + B B^T = 0, solved as a Kronecker system in
    `digits`-digit arithmetic (shares nothing with the code under test)."""
    with mpmath.workdps(digits):
        n = A.shape[0]
        K = mpmath.zeros(n * n, n * n)
        for i in range(n):
            for j in range(n):
                for k in range(n):
                    K[i * n + j, k * n + j] += mpmath.mpf(A[i, k])
                    K[i * n + j, i * n + k] += mpmath.mpf(A[j, k])
        Q = [mpmath.mpf(-sum(B[i, r] * B[j, r] for r in range(B.shape[1])))
             for i in range(n) for j in range(n)]
        x = mpmath.lu_solve(K, mpmath.matrix(Q))
        out = []
        for c in C:
            var = mpmath.fsum(mpmath.mpf(c[i]) * x[i * n + j] * mpmath.mpf(c[j])
                              for i in range(n) for j in range(n))
            out.append(float(mpmath.sqrt(var)))
        return np.array(out)


def _cases():
    rng = np.random.default_rng(2026)
    for name in registry.names():
        car = quartercar.build(name)
        free = list(car.layout.elements)
        for draw in range(2):
            scale = np.exp(rng.uniform(-1.0, 1.0, len(free))) if draw else np.ones(len(free))
            yield name, car, free, np.array([car.params[k] for k in free]) * scale


CASES = list(_cases())


@pytest.mark.parametrize("name, car, free, theta", CASES, ids=[
    f"{c[0]}-{'values' if i % 2 == 0 else 'random'}" for i, c in enumerate(CASES)])
def test_rms_equals_a_40_digit_solution_and_python_control(name, car, free, theta):
    for road in ROADS:
        obj = _exact.Objective(car, free, road)
        J, _, info = obj.evaluate_many(theta, ())
        if info[0, 0] == _exact.UNSTABLE:        # a random draw may ring for ever
            continue
        assert info[0, 0] == _exact.OK
        pert = quartercar.build(car.layout, {**car.params, **dict(zip(free, theta))})
        c = pert.c
        A, B, C = linear.noise_system(pert, c, road)
        exact = _reference_rms(A, B, C)
        np.testing.assert_allclose(J[0], exact, rtol=1e-12, atol=0)
        # python-control (SciPy's Bartels-Stewart) is itself off by up to ~4e-11 on some
        # points: the compiled values are as close to it as its own error allows
        pc = np.array(list(linear.stationary_rms(pert, c, road).values()))
        assert np.all(np.abs(J[0] - pc) <= np.abs(pc - exact) + 1e-12 * exact)


def test_gradient_against_central_differences_and_rows_on_request():
    car = quartercar.build("S4")
    free = ["k1", "c", "k2", "k3", "k4", "b"]
    obj = _exact.Objective(car, free, Road())
    theta = np.array([car.params[k] for k in free])
    J, g = obj.evaluate(theta)
    for k in range(len(free)):
        h = 1e-5 * theta[k]
        up, dn = theta.copy(), theta.copy()
        up[k] += h
        dn[k] -= h
        fd = (obj.value(up) - obj.value(dn)) / (2 * h)
        # round-off of the difference ~ 1e-11 J / theta_k: a slope below that is zero to it
        assert np.all(np.abs(g[:, k] - fd) <= 1e-6 * np.abs(fd) + 1e-8 * J / theta[k]), k
    only_j3 = obj.gradient(theta, (2,))
    assert np.all(only_j3[:2] == 0) and np.array_equal(only_j3[2], g[2])


def test_a_batch_is_the_points_one_by_one_bit_for_bit_and_counted():
    car = quartercar.build("tid", vehicle="smith_wang2004")
    free = ["c", "k2", "b"]
    obj = _exact.Objective(car, free, ROADS[1])
    rng = np.random.default_rng(5)
    thetas = np.array([car.params[k] for k in free]) * np.exp(rng.uniform(-0.5, 0.5, (7, 3)))
    J, g, info = obj.evaluate_many(thetas)
    assert obj.n_evals == 7 and np.all(info[:, 0] == _exact.OK)
    for r in range(7):
        Jr, gr = obj.evaluate(thetas[r])
        assert np.array_equal(Jr, J[r]) and np.array_equal(gr, g[r])
    assert obj.n_evals == 14
    obj.gradient(thetas[0])
    assert obj.n_evals == 14                  # a gradient of an evaluated point is not counted


def test_refusals_name_their_cause(monkeypatch):
    car = quartercar.build("S0")
    obj = _exact.Objective(car, ["k1", "c"], Road())
    with pytest.raises(NumericalError, match="unstable"):
        obj.value([22000.0, -500.0])                     # negative damping: grows
    with pytest.raises(NumericalError, match="not finite"):
        obj.value([22000.0, np.nan])
    with pytest.raises(NumericalError, match="modes span"):
        obj.value([22000.0, 1e12])                       # locks the masses: 1e-9 to 1e10 rad/s
    monkeypatch.setattr(linear, "LYAP_RESIDUAL", 1e-300)
    with pytest.raises(NumericalError, match="ill-conditioned design point"):
        obj.value([22000.0, 1000.0])
