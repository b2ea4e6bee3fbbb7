"""Butcher tableau of the Dormand–Prince 5(4) pair, as used by scipy's ``RK45``.

Data only; ``tests/test_tableau.py`` checks the order conditions.

The pair is Dormand & Prince's "RK5(4)7M" method [1]_.  The step is advanced
with the 5th-order weights ``B`` (local extrapolation) and the error is estimated
with the embedded 4th-order weights ``B_hat``, stored here as the difference
``E = [B, 0] - B_hat`` over all seven stages (the seventh stage is the derivative
at the new point, first-same-as-last).  ``P`` holds the coefficients of
Shampine's 4th-order continuous extension, with the free parameter at the
optimum value given in [2]_.

The shapes and values are exactly scipy's ``scipy.integrate.RK45`` attributes
(same Python fractions, hence bit-identical doubles), so a step taken here and a
step taken by scipy differ only by floating-point summation order.

References
----------
.. [1] J. R. Dormand, P. J. Prince, "A family of embedded Runge-Kutta
       formulae", J. Comput. Appl. Math. 6 (1), 19-26, 1980.
.. [2] L. W. Shampine, "Some Practical Runge-Kutta Formulas", Math. Comp. 46
       (173), 135-150, 1986.
.. [3] E. Hairer, S. P. Nørsett, G. Wanner, "Solving Ordinary Differential
       Equations I: Nonstiff Problems", 2nd ed., Sect. II.4 (step-size
       control), II.5 (Table 5.2) and II.6 (dense output).
"""

import numpy as np

#: Order of the method used to advance the solution.
ORDER = 5
#: Order of the embedded method used for the error estimate.
ERROR_ESTIMATOR_ORDER = 4
#: Number of stages of one step (the FSAL stage is the 7th row of ``K``).
N_STAGES = 6

#: Nodes, shape (6,).
C = np.array([0, 1/5, 3/10, 4/5, 8/9, 1])

#: Stage coefficients, shape (6, 5); row ``s`` combines stages ``0 .. s-1``.
A = np.array([
    [0, 0, 0, 0, 0],
    [1/5, 0, 0, 0, 0],
    [3/40, 9/40, 0, 0, 0],
    [44/45, -56/15, 32/9, 0, 0],
    [19372/6561, -25360/2187, 64448/6561, -212/729, 0],
    [9017/3168, -355/33, 46732/5247, 49/176, -5103/18656],
])

#: 5th-order weights, shape (6,).
B = np.array([35/384, 0, 500/1113, 125/192, -2187/6784, 11/84])

#: Error weights ``[B, 0] - B_hat`` over the 7 stages, shape (7,).
E = np.array([-71/57600, 0, 71/16695, -71/1920, 17253/339200, -22/525, 1/40])

#: Dense-output matrix, shape (7, 4): ``Q = K.T @ P`` and
#: ``y(t_old + sigma*h) = y_old + h * sum_j Q[:, j] * sigma**(j + 1)``.
P = np.array([
    [1, -8048581381/2820520608, 8663915743/2820520608,
     -12715105075/11282082432],
    [0, 0, 0, 0],
    [0, 131558114200/32700410799, -68118460800/10900136933,
     87487479700/32700410799],
    [0, -1754552775/470086768, 14199869525/1410260304,
     -10690763975/1880347072],
    [0, 127303824393/49829197408, -318862633887/49829197408,
     701980252875/199316789632],
    [0, -282668133/205662961, 2019193451/616988883, -1453857185/822651844],
    [0, 40617522/29380423, -110615467/29380423, 69997945/29380423],
])
