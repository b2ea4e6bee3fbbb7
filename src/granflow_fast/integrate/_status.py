"""Status codes of the compiled integrator and their messages.

The kernels return one of these integers; :data:`MESSAGES` is the table the
Python layer turns them into (``OdeResult.message``), as scipy's ``MESSAGES``.
"""

SUCCESS = 0              #: reached t_bound
TERMINATED = 1           #: a terminal event occurred
STEP_UNDERFLOW = -1      #: step size below 10 spacings of t
MAX_STEPS_REACHED = -2   #: max_steps accepted steps without reaching t_bound
NON_FINITE = -3          #: NaN or inf in the derivative or the state
EVENT_OVERFLOW = -4      #: more occurrences of an event than ev_capacity

#: Message for each status code (``OdeResult.code``).
MESSAGES = {
    SUCCESS: "The solver successfully reached the end of the integration "
             "interval.",
    TERMINATED: "A termination event occurred.",
    STEP_UNDERFLOW: "Required step size is less than spacing between "
                    "numbers.",
    MAX_STEPS_REACHED: "The maximum number of steps (max_steps) was taken "
                       "before the end of the integration interval.",
    NON_FINITE: "The derivative or the state became non-finite (NaN or "
                "inf).",
    EVENT_OVERFLOW: "An event occurred more often than the event record "
                    "capacity; counts are complete, records are not.",
}
