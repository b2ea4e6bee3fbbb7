"""solve_ivp reuses the last call's validated settings while the arguments
compare equal (_options.Prepared): a later call must still see every
change."""

import math
import warnings

import numpy as np
import pytest

import _problems as P
from granflow_fast.integrate import solve_ivp

OMEGA = 1.0
SPAN = (0.0, 10.0)
Y0 = np.array([1.0, 0.0])


def osc(**kwargs):
    return solve_ivp(P.oscillator, kwargs.pop("t_span", SPAN), Y0,
                     args=(OMEGA,), **kwargs)


def roots(k):
    # Zeros of x = cos t: (j + 1/2) pi, j = 0 .. k - 1.
    return (np.arange(k) + 0.5) * math.pi / OMEGA


def test_event_attributes_are_read_on_every_call(monkeypatch):
    ev = P.osc_position
    opts = dict(events=ev, rtol=1e-10, atol=1e-12)
    monkeypatch.setattr(ev, "terminal", True, raising=False)
    res = osc(**opts)
    assert res.status == 1 and res.t_events[0].size == 1
    monkeypatch.setattr(ev, "terminal", 2)
    res = osc(**opts)
    assert res.status == 1
    np.testing.assert_allclose(res.t_events[0], roots(2), rtol=1e-9)
    assert res.t[-1] == res.t_events[0][-1]
    monkeypatch.setattr(ev, "terminal", False)
    res = osc(**opts)
    assert res.status == 0
    np.testing.assert_allclose(res.t_events[0], roots(3), rtol=1e-9)
    # x = cos t falls through its even-numbered zeros
    monkeypatch.setattr(ev, "direction", -1.0, raising=False)
    res = osc(**opts)
    np.testing.assert_allclose(res.t_events[0], roots(3)[::2], rtol=1e-9)
    monkeypatch.setattr(ev, "direction", 1)
    res = osc(**opts)
    np.testing.assert_allclose(res.t_events[0], roots(3)[1::2], rtol=1e-9)


@pytest.mark.parametrize("name", ["max_steps", "n_sub"])
def test_a_bool_count_is_refused_after_an_equal_int(name):
    # True == 1, but True is not a count.
    assert osc(**{name: 1}).t.size >= 2
    with pytest.raises(ValueError, match=name):
        osc(**{name: True})


def test_rtol_floor_warns_on_every_call():
    for _ in range(2):
        with pytest.warns(UserWarning, match="rtol"):
            osc(rtol=1e-20, atol=1e-12)


def test_a_setting_whose_comparison_is_not_a_bool_gets_the_usual_error():
    osc(max_step=1.0)
    with pytest.raises(ValueError, match="max_step"):
        osc(max_step=np.array([1.0, 2.0]))


def test_first_step_is_checked_against_each_span():
    assert osc(first_step=0.5, t_span=(0.0, 1.0)).success
    with pytest.raises(ValueError, match="first_step"):
        osc(first_step=0.5, t_span=(0.0, 0.1))


def test_reused_and_fresh_settings_give_identical_results():
    # A numpy float atol takes the path that validates every time; the
    # plain-float calls in between reuse and replace the cached settings.
    for rtol, events, dense in [(1e-3, None, False), (1e-8, P.osc_position,
                                                       True),
                                (1e-3, None, False), (1e-8, None, True),
                                (1e-8, P.osc_position, True)]:
        kw = dict(rtol=rtol, events=events, dense_output=dense)
        cached = [osc(atol=1e-9, **kw) for _ in range(2)]
        fresh = osc(atol=np.float64(1e-9), **kw)
        for res in cached:
            np.testing.assert_array_equal(res.t, fresh.t)
            np.testing.assert_array_equal(res.y, fresh.y)
            assert res.nfev == fresh.nfev
            assert (res.t_events is None) == (events is None)
            if events is not None:
                np.testing.assert_array_equal(res.t_events[0],
                                              fresh.t_events[0])
            if dense:
                tt = np.linspace(*SPAN, 7)
                np.testing.assert_array_equal(res.sol(tt), fresh.sol(tt))
            else:
                assert res.sol is None


def test_same_settings_another_fun_or_length():
    opts = dict(rtol=1e-9, atol=1e-12)
    res = osc(**opts)
    np.testing.assert_allclose(res.y[:, -1], [math.cos(10.0),
                                              -math.sin(10.0)], atol=1e-7)
    for n in (1, 3, 1):
        y0 = np.linspace(1.0, 2.0, n)
        res = solve_ivp(P.gauss, (0.0, 1.0), y0, **opts)
        np.testing.assert_allclose(res.y[:, -1], P.gauss_exact(1.0, y0),
                                   rtol=1e-7)
    # and an atol array of the wrong length for this y0 is still refused
    with pytest.raises(ValueError, match="atol.*shape"):
        solve_ivp(P.gauss, (0.0, 1.0), np.ones(2), rtol=1e-9,
                  atol=np.full(3, 1e-12))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert osc(**opts).success


def test_equal_settings_are_validated_once(monkeypatch):
    # Positive control for the tests above: the reuse does happen.
    from granflow_fast.integrate import _options
    calls = []
    real = _options.prepare

    def spy(*a):
        calls.append(a)
        return real(*a)

    monkeypatch.setattr(_options, "prepare", spy)
    for t_end in (1.0, 2.0, 3.0):   # t_span is not part of the settings
        osc(rtol=1e-6, atol=1e-9, t_span=(0.0, t_end))
    assert len(calls) == 1
    osc(rtol=1e-7, atol=1e-9)
    osc(rtol=1e-7, atol=np.full(2, 1e-9))   # an array: validated each time
    osc(rtol=1e-7, atol=np.full(2, 1e-9))
    assert len(calls) == 4


def _spy_entry(prep, calls):
    # Replace the kept entry point by a wrapper that counts its calls.
    types, entry, addrs = prep.entry

    def spy(*a):
        # a[3] is (addrs, args) for the generic kernel
        calls.append(a[3] if addrs is None else a[3][1])
        return entry(*a)

    prep.entry = (types, spy, addrs)


def test_the_compiled_entry_point_is_kept_per_argument_types():
    from granflow_fast.integrate import ivp
    opts = dict(rtol=1e-8, atol=1e-10, events=P.osc_position)
    first = osc(**opts)
    prep = ivp._LAST
    assert prep.entry[0] == (float,) and prep.entry[1] is not None
    calls = []
    _spy_entry(prep, calls)
    again = osc(**opts)
    assert calls == [(OMEGA,)]
    for field in ("t", "y"):
        np.testing.assert_array_equal(again[field], first[field])
    np.testing.assert_array_equal(again.t_events[0], first.t_events[0])
    # np.float64 is another Python type (the same numba type): the
    # dispatcher is used and the entry kept is for np.float64 args.
    res = solve_ivp(P.oscillator, SPAN, Y0, args=(np.float64(OMEGA),),
                    **opts)
    assert len(calls) == 1 and prep.entry[0] == (np.float64,)
    np.testing.assert_array_equal(res.y, first.y)
    # Back to a float: the dispatcher again, same answer.
    np.testing.assert_array_equal(osc(**opts).y, first.y)
    assert prep.entry[0] == (float,)


def test_array_args_always_take_the_dispatcher():
    from granflow_fast.integrate import ivp
    M = np.array([[0.0, 1.0], [-4.0, 0.0]])
    for _ in range(2):
        res = solve_ivp(P.linear, (0.0, 1.0), Y0, args=(M,), rtol=1e-9,
                        atol=1e-12)
        np.testing.assert_allclose(res.y[:, -1], [math.cos(2.0),
                                                  -2.0 * math.sin(2.0)],
                                   atol=1e-7)
        assert ivp._LAST.entry == (None, None, None)


def test_python_ints_beyond_int64_are_not_given_the_int64_entry():
    from granflow_fast.integrate import ivp
    assert ivp._ints_fit((1.0, 2 ** 63 - 1, -2 ** 63, True))
    assert not ivp._ints_fit((2 ** 63,))
    assert not ivp._ints_fit((1.0, -2 ** 63 - 1))
