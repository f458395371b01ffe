"""Driver inputs: the pursuer's ramp steering (Eq. 1)."""

from pitsim.core._jit import jit


@jit
def ramp_steering(time, steer_start, steering_wheel_rate, steering_ratio, max_steering_wheel_angle):
    """Front road-wheel angle [rad] of the ramp steering input (Eq. 1).

    delta_SW(t) = k_delta (t - steer_start) for t >= steer_start, 0 before, limited to the
    steering lock; the road wheels turn delta_SW / i_SW. time, steer_start [s];
    steering_wheel_rate k_delta [rad/s] (sign = direction); steering_ratio i_SW [-];
    max_steering_wheel_angle [rad].
    """
    if time <= steer_start:
        return 0.0
    wheel = steering_wheel_rate * (time - steer_start)
    if wheel > max_steering_wheel_angle:
        wheel = max_steering_wheel_angle
    elif wheel < -max_steering_wheel_angle:
        wheel = -max_steering_wheel_angle
    return wheel / steering_ratio
