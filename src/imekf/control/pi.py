"""Discrete PI controller with anti-windup, for current and speed loops.

Form
----
Parallel (independent-gain) PI with a forward-Euler integrator whose state
``I`` is kept in output units (e.g. V for a current controller, N m or A for
a speed controller)::

    v[k]   = kp * e[k] + I[k]                    (unsaturated output)
    u[k]   = clip(v[k], output_min, output_max)  (applied output)
    I[k+1] = clip(I[k] + ki * T * e[k], output_min, output_max)

Anti-windup is by conditional integration (clamping): the increment
``ki * T * e[k]`` is skipped when the output is saturated and the increment
would drive it further into saturation.  The integrator is in addition kept
inside the output limits, so after a long saturation the output leaves the
limit as soon as the error changes sign.

The state is passed in and returned explicitly so the function can be called
from compiled simulation loops; it is compiled with numba and works on float
scalars.  The vector limit for d-q current references is
:func:`imekf.frames.limit_vector`.
"""

from __future__ import annotations

from imekf.precompiled import njit


@njit(cache=True)
def pi_step(
    error: float,
    integral: float,
    kp: float,
    ki: float,
    sample_period: float,
    output_min: float,
    output_max: float,
) -> tuple[float, float]:
    """One sample of a discrete PI controller with anti-windup.

    Parameters
    ----------
    error : float
        Control error ``e[k] = reference - measurement`` at this sample, in
        the units of the controlled quantity (e.g. A or rad/s).
    integral : float
        Integrator state ``I[k]``, in output units (e.g. V).
    kp : float
        Proportional gain, in output units per error unit (e.g. V/A).
    ki : float
        Integral gain, in output units per error unit per second
        (e.g. V/(A s)); ``ki = kp / T_i`` for an integral time ``T_i`` in s.
    sample_period : float
        Controller sample period ``T``, in s.
    output_min, output_max : float
        Output limits, in output units; ``output_min <= output_max`` is
        assumed and not checked.

    Returns
    -------
    output : float
        ``u[k] = clip(kp * e[k] + I[k], output_min, output_max)``.
    new_integral : float
        ``I[k+1]``: ``I[k] + ki * T * e[k]``, or ``I[k]`` if the output is
        saturated and the increment points further into the saturation;
        then clipped to ``[output_min, output_max]``.
    """
    unsaturated = kp * error + integral
    output = min(max(unsaturated, output_min), output_max)
    increment = ki * sample_period * error
    winding_up = (unsaturated >= output_max and increment > 0.0) or (
        unsaturated <= output_min and increment < 0.0
    )
    new_integral = integral if winding_up else integral + increment
    new_integral = min(max(new_integral, output_min), output_max)
    return output, new_integral
