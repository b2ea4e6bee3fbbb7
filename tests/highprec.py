"""High-precision ground truth for the tests (mpmath, ``mp.dps >= 30``).

Independent of :mod:`granflow_fast.reference` on purpose: no ODE is integrated
and no closed form of the integral J is used.

* ``J(Y) = ∫_0^Y Ŷ² μ_Y dŶ`` (Eq. 26) by :func:`mpmath.quad` in ``u = sqrt(Y)``,
  cumulatively from anchors at u = 1, 2, 4, ... (so that the pole of the Jop
  integrand at u = -1 stays at a distance comparable to each piece) and from the
  values already computed (memoised per law);
* H* (Eq. 30, ``B*(H*) = 1/2`` with the corrected Eq. 28) by
  :func:`mpmath.findroot` with a bracketing solver (Anderson–Björck) on
  ``[H_c, H_hi]``;
* the Bagnold line (Sect. 4.2.1) only through its Y-integrals, with the general
  first integral of Eq. 26 (not its B = B* simplification):

  .. math::

      X_s = \\int_0^{H^*}\\frac{F}{\\sqrt{\\mu^2Y^2 - F^2}}dY, \\quad
      \\ell_s = \\int_0^{H^*}\\frac{\\mu Y}{\\sqrt{\\mu^2Y^2 - F^2}}dY, \\quad
      A_s = \\int_0^{H^*}\\frac{Y F}{\\sqrt{\\mu^2Y^2 - F^2}}dY,

  (the last is ``∫ X dY`` integrated by parts).  Each is split at ``H*/2``:
  tanh-sinh on ``[0, H*/2]`` (with extra split points at Y = 4^k when H* is
  large, where μ changes on the scale Y ~ 1), Gauss–Legendre in ``v`` with
  ``Y = H* - v²`` on ``[H*/2, H*]``, which removes the 1/sqrt endpoint
  singularity.  The three integrals share their nodes (memoised).
* the physical scalars of Eqs. 37, 39 and App. B, and Λ(R) of Eq. 14.

Import from the tests as ``from highprec import ...`` (``tests/conftest.py`` puts
this folder on ``sys.path``).  ``noslip`` results are also kept on disk between sessions when
``GRANFLOW_TEST_REFERENCE_CACHE`` names a directory (the test suite sets it), in a file keyed
on this module's source and the mpmath version.
"""

from __future__ import annotations

import bisect
import hashlib
import json
import os
from pathlib import Path

import mpmath as mp

__all__ = [
    "DPS",
    "MpJop",
    "MpLinear",
    "J",
    "B_star",
    "B_max",
    "H_star",
    "bagnold_integrals",
    "surface_slope",
    "noslip",
    "Lambda",
]

#: Working precision (decimal digits).
DPS = 30

mpf = mp.mpf

#: Precision at which law parameters are stored: a decimal string such as
#: "0.38" is then exact to far beyond the working precision, whatever mp.dps is
#: when the law is made (the memo keys are the parameter values).
PARAM_DPS = 60


def _param(x):
    """A law parameter: strings are parsed at PARAM_DPS digits, floats taken exactly."""
    with mp.workdps(PARAM_DPS):
        return mpf(x)


# Memo of noslip() results: (theta_deg, law key, a, d, g, dps) -> dict.
_NOSLIP_CACHE: dict = {}

#: Directory of a memo of noslip() kept on disk across sessions (tests/conftest.py sets it;
#: unset, nothing is written).  The file is keyed on this module's source and the mpmath
#: version, so that a value is never read back from another computation.
DISK_MEMO_ENV = "GRANFLOW_TEST_REFERENCE_CACHE"
_DISK: dict | None = None


def _disk_file():
    root = os.environ.get(DISK_MEMO_ENV)
    if not root:
        return None
    h = hashlib.sha256(Path(__file__).read_bytes())
    h.update(mp.__version__.encode())
    return Path(root) / f"highprec-noslip-{h.hexdigest()[:16]}.json"


def _disk_key(key):
    theta, law_key, a, d, g, dps = key
    with mp.workdps(PARAM_DPS):
        law_text = [x if isinstance(x, str) else mp.nstr(x, PARAM_DPS) for x in law_key]
    return json.dumps([repr(theta), law_text, repr(a), repr(d), repr(g), dps])


def _disk_load(key):
    """A stored noslip() result (mpf values restored to 20 digits beyond DPS), or None."""
    global _DISK
    path = _disk_file()
    if path is None:
        return None
    if _DISK is None:
        try:
            _DISK = json.loads(path.read_text())
        except (OSError, ValueError):
            _DISK = {}
    entry = _DISK.get(_disk_key(key))
    if entry is None:
        return None
    with mp.workdps(PARAM_DPS):
        return {k: (v if k == "theta_deg" else mp.mpf(v)) for k, v in entry.items()}


def _disk_store(key, res):
    path = _disk_file()
    if path is None or _DISK is None:
        return
    with mp.workdps(PARAM_DPS):
        _DISK[_disk_key(key)] = {k: (v if k == "theta_deg" else mp.nstr(v, DPS + 20))
                                 for k, v in res.items()}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(_DISK, indent=0))
        os.replace(tmp, path)
    except OSError:  # a read-only checkout: the session memo still works
        pass


class MpJop:
    """Eq. 31 in mpmath: ``μ(Y) = μs + Δμ/(sqrt(Y) + 1)``, ``μ_Y = -Δμ/(2 sqrt(Y)(sqrt(Y)+1)²)``."""

    def __init__(self, mu_s="0.38", mu_2="0.64", I0="0.28"):
        self.mu_s, self.mu_2, self.I0 = _param(mu_s), _param(mu_2), _param(I0)
        with mp.workdps(PARAM_DPS):
            self.dmu = self.mu_2 - self.mu_s
        self.key = ("jop", self.mu_s, self.mu_2, self.I0)

    def mu(self, Y):
        return self.mu_s + self.dmu / (mp.sqrt(Y) + 1)

    def dmu_dY(self, Y):
        r = mp.sqrt(Y)
        return -self.dmu / (2 * r * (r + 1) ** 2)

    def mu_surface(self):
        return self.mu_2

    def H_c(self, t):
        """``μ(H_c) = tan θ``."""
        return (self.dmu / (t - self.mu_s) - 1) ** 2

    def admits(self, t):
        return self.mu_s < t < self.mu_2


class MpLinear:
    """``μ(Y) = μs + b I_ref / sqrt(Y)``, ``μ_Y = -b I_ref / (2 Y^{3/2})``."""

    def __init__(self, mu_s="0.38", b="1", I_ref="1"):
        self.mu_s, self.b, self.I0 = _param(mu_s), _param(b), _param(I_ref)
        self.key = ("linear", self.mu_s, self.b, self.I0)

    def mu(self, Y):
        return self.mu_s + self.b * self.I0 / mp.sqrt(Y)

    def dmu_dY(self, Y):
        return -self.b * self.I0 / (2 * Y * mp.sqrt(Y))

    def mu_surface(self):
        return mp.inf

    def H_c(self, t):
        return (self.b * self.I0 / (t - self.mu_s)) ** 2

    def admits(self, t):
        return self.mu_s < t


def _hp(func):
    """Run ``func`` at ``max(DPS, mp.dps)`` digits."""

    def wrapper(*args, **kwargs):
        with mp.workdps(max(DPS, mp.mp.dps)):
            return func(*args, **kwargs)

    wrapper.__name__, wrapper.__doc__ = func.__name__, func.__doc__
    return wrapper


def _tan_deg(theta_deg):
    return mp.tan(mp.radians(mpf(theta_deg)))


# J tables, one per (law, precision): J depends on the law only, not on θ or H,
# so every node of every quadrature reuses the values already computed.
_J_TABLES: dict = {}


class _JTable:
    """Cumulative ``J`` in ``u = sqrt(Y)``: anchors at u = 0, 1, 2, 4, ... and memo.

    ``J(u) = J(u_k) + ∫_{u_k}^{u} 2t⁵ μ_Y(t²) dt`` from the nearest known ``u_k <=
    u``; the anchors keep every such piece no longer than its distance to the
    origin, so the pole of the Jop integrand at ``t = -1`` never comes close and
    Gauss–Legendre converges in a few levels.
    """

    def __init__(self, law):
        self.law = law
        self.u = [mpf(0)]  # sorted
        self.J = {mpf(0): mpf(0)}
        self.anchor = mpf(0)  # largest anchor computed so far

    def _piece(self, a, b):
        # mp.quad's convergence test is absolute: integrate f/|f(b)| so that a
        # piece at tiny u (J ~ u^5) is still resolved to relative precision.
        f = lambda t: 2 * t**5 * self.law.dmu_dY(t * t)  # noqa: E731
        scale = abs(f(b))
        return scale * mp.quad(lambda t: f(t) / scale, [a, b], method="gauss-legendre")

    def _add(self, u, val):
        bisect.insort(self.u, u)
        self.J[u] = val

    def _from_below(self, u):
        lo = self.u[bisect.bisect_right(self.u, u) - 1]
        val = self.J[lo] + self._piece(lo, u)
        self._add(u, val)
        return val

    def __call__(self, u):
        val = self.J.get(u)
        if val is not None:
            return val
        while self.anchor < u:  # anchors 1, 2, 4, ... up to u
            self.anchor = mpf(1) if self.anchor == 0 else 2 * self.anchor
            if self.anchor not in self.J:
                self._from_below(self.anchor)
        val = self.J.get(u)  # u may itself have been an anchor
        return self._from_below(u) if val is None else val


@_hp
def J(Y, law):
    """``J(Y) = ∫_0^Y Ŷ² μ_Y dŶ = ∫_0^{sqrt Y} 2u⁵ μ_Y(u²) du`` by :func:`mpmath.quad`.

    Piecewise (see :class:`_JTable`), memoised per law and precision.
    """
    Y = mpf(Y)
    if Y == 0:
        return mpf(0)
    key = (law.key, mp.mp.prec)
    table = _J_TABLES.get(key)
    if table is None:
        table = _J_TABLES[key] = _JTable(law)
    return table(mp.sqrt(Y))


@_hp
def B_star(H, t, law):
    """Eq. 28 (corrected): ``H² (tan θ - μ(H)) / (-2 J(H))``."""
    H = mpf(H)
    return H**2 * (t - law.mu(H)) / (-2 * J(H, law))


@_hp
def B_max(H, t, law):
    """Eq. 25 (corrected): ``1/2 + (tan θ - μ(H)) / (-2 H μ_Y(H))``."""
    H = mpf(H)
    return mpf(1) / 2 + (t - law.mu(H)) / (-2 * H * law.dmu_dY(H))


@_hp
def H_star(t, law):
    """Fixed point ``B*(H*) = 1/2`` (Eq. 30) by a bracketed :func:`mpmath.findroot`.

    Parameters
    ----------
    t : mpf
        tan θ.
    law : MpJop or MpLinear
    """

    def f(H):
        # (2 B* - 1) D / H²: the sign of B* - 1/2, of order one.
        return 2 * (t - law.mu(H)) + 2 * J(H, law) / H**2

    lo = law.H_c(t)
    hi = 2 * lo
    while f(hi) <= 0:
        lo, hi = hi, 2 * hi
    H = mp.findroot(f, (lo, hi), solver="anderson")
    # Anderson's stopping test looks at its bracket, and it has been seen to
    # stop at 1e-17 relative; polish with secant steps, which findroot verifies.
    H = mp.findroot(f, (H, H * (1 + mp.mpf(10) ** (-mp.mp.dps // 2))), solver="secant")
    if not lo < H < hi:  # pragma: no cover
        raise ArithmeticError("H* left its bracket")
    return H


def _line_integrands(t, law, H, B=mpf(1) / 2):
    """Memoised node evaluation: Y -> (F, μY, sqrt(μ²Y² - F²)), on the line
    from (0, H) with B = B*(H) (1/2 at H*)."""
    memo = {}

    def node(Y):
        val = memo.get(Y)
        if val is None:
            # Eq. 26 with B = B*(H): the constant (mu(H) - t) H - 2B J(H)/H
            # vanishes by Eq. 28 (to working precision), leaving
            # F = Y t + 2B J(Y)/H; kept, it would be O(10^-dps H) noise that
            # makes F > mu Y at the tanh-sinh nodes next to Y = 0.
            F = Y * t + 2 * B * J(Y, law) / H
            muY = law.mu(Y) * Y
            val = (F, muY, mp.sqrt((muY - F) * (muY + F)))
            memo[Y] = val
        return val

    return node


@_hp
def bagnold_integrals(t, law, H=None):
    """``X_s``, ``ℓ_s``, ``A_s`` of the Bagnold line (B = 1/2 from (0, H*)),
    or, given H, of the line from (0, H) with B = B*(H) (Eq. 28).

    Returns
    -------
    dict
        ``H_star``, ``X_s``, ``ell_s``, ``A_s`` (mpf) and ``err`` (the largest
        quadrature error estimate, relative).
    """
    if H is None:
        H, B = H_star(t, law), mpf(1) / 2
    else:
        H = mpf(H)
        B = B_star(H, t, law)
    node = _line_integrands(t, law, H, B)
    half = H / 2
    lower = [mpf(0)]
    k = mpf(1)
    while k < half / 4:
        lower.append(k)
        k *= 4
    lower.append(half)
    vmax = mp.sqrt(half)

    def lower_part(which):
        def g(Y):
            F, muY, sq = node(Y)
            return (F, muY, Y * F)[which] / sq

        return mp.quad(g, lower, error=True)

    def upper_part(which):
        def g(v):
            Y = H - v * v
            F, muY, sq = node(Y)
            return 2 * v * (F, muY, Y * F)[which] / sq

        return mp.quad(g, [0, vmax], method="gauss-legendre", error=True)

    vals, errs = [], []
    for which in range(3):
        lo, elo = lower_part(which)
        up, eup = upper_part(which)
        vals.append(lo + up)
        errs.append((elo + eup) / abs(lo + up))
    return {"H_star": H, "X_s": vals[0], "ell_s": vals[1], "A_s": vals[2], "err": max(errs)}


@_hp
def surface_slope(t, law, H):
    """``dY/dX`` at the surface as the limit ``-sqrt(μ²Y² - F²)/F``, ``Y -> 0`` (cf. Eq. 33).

    Evaluated at ``Y = H 10^(-2 dps)``, where the neglected terms (``O(sqrt Y)``)
    are below the working precision.
    """
    Y = H * mpf(10) ** (-2 * mp.mp.dps)
    node = _line_integrands(t, law, H)
    F, _, sq = node(Y)
    return -sq / F


def noslip(theta_deg, half_width=0.05, diameter=0.5e-3, g=9.81, law=None):
    """No-slip Bagnold zone in mpmath: the scalars of ``solve_noslip``.

    Parameters
    ----------
    theta_deg : float
        Inclination [degrees] (the float is taken exactly).
    half_width, diameter, g : float
        a [m], d [m], gravity [m/s²] (taken exactly).
    law : MpJop or MpLinear, optional
        Default :class:`MpJop`.

    Returns
    -------
    dict
        mpf values ``tan_theta``, ``H_star``, ``psi_star``, ``B_max_at_H_star``,
        ``X_s``, ``ell_s``, ``A_s``, ``L_theta``, ``h_bagnold``, ``h_over_a``,
        ``surface_slope``, ``C``, ``v_max``, ``q``, ``q_paper``, ``q_ratio``,
        ``err``; memoised per arguments and precision.
    """
    if law is None:
        law = MpJop()
    key = (float(theta_deg), law.key, float(half_width), float(diameter), float(g), mp.mp.dps)
    if key in _NOSLIP_CACHE:
        return _NOSLIP_CACHE[key]
    stored = _disk_load(key)
    if stored is not None:
        _NOSLIP_CACHE[key] = stored
        return stored
    with mp.workdps(max(DPS, mp.mp.dps)):
        t = _tan_deg(theta_deg)
        a, d, gg = mpf(half_width), mpf(diameter), mpf(g)
        I = bagnold_integrals(t, law)
        H, Xs, ell, As = I["H_star"], I["X_s"], I["ell_s"], I["A_s"]
        L = ell / Xs
        h_B = a * H / Xs
        cos = mp.cos(mp.radians(mpf(theta_deg)))
        C = law.I0 / d * mp.sqrt(gg * cos / H)
        q_paper = C * L * h_B ** mpf(2.5) / 7
        # q = (1/2a) ∫ w(0,h) dA/dh dh, A(h) = 2 A_s (h/H*)², w of Eq. 37.
        q = 2 * As / (a * H**2) * C * h_B ** mpf(3.5) / 7
        res = {
            "theta_deg": theta_deg,
            "tan_theta": t,
            "H_star": H,
            "psi_star": -mp.log(H) / 2,
            "B_max_at_H_star": B_max(H, t, law),
            "B_star_at_H_star": B_star(H, t, law),
            "X_s": Xs,
            "ell_s": ell,
            "A_s": As,
            "L_theta": L,
            "h_bagnold": h_B,
            "h_over_a": H / Xs,
            "surface_slope": surface_slope(t, law, H),
            "C": C,
            "v_max": 2 * C * h_B ** mpf(1.5) / 3,
            "q": q,
            "q_paper": q_paper,
            "q_ratio": q / q_paper,
            "err": I["err"],
        }
    _NOSLIP_CACHE[key] = res
    _disk_store(key, res)
    return res


@_hp
def Lambda(R):
    """Eq. 14: ``Λ = (1 + R) / (1 + arccos(-1/R)/k)``, ``k = sqrt(R² - 1)``, R > 1 (exact input)."""
    with mp.workdps(max(DPS, mp.mp.dps)):
        R = mpf(R)
        if R <= 1:
            return mp.nan
        k = mp.sqrt(R * R - 1)
        return (1 + R) / (1 + mp.acos(-1 / R) / k)
