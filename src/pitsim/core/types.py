"""Named data of the core: vehicle parameters and states (SI units, radians)."""

from typing import NamedTuple

GRAVITY = 9.80665  # [m/s^2], standard gravity


class VehicleParams(NamedTuple):
    """Parameters of one vehicle (Table 1 of the paper plus its outline)."""

    a: float  # CG to front axle [m]
    b: float  # CG to rear axle [m]
    cornering_front: float  # C_f, per axle [N/rad]
    cornering_rear: float  # C_r, per axle [N/rad]
    roll_damping: float  # D_s [N m s/rad]
    roll_stiffness: float  # K_s [N m/rad]
    roll_arm: float  # h, sprung-mass CG above the roll axis [m]
    cg_height: float  # h_CG, CG above ground [m]
    steering_ratio: float  # i_SW, steering-wheel to road-wheel angle [-]
    roll_inertia: float  # I_xxs, sprung mass about the roll axis [kg m^2]
    product_inertia: float  # I_xz [kg m^2]
    yaw_inertia: float  # I_zz [kg m^2]
    mass_nonrolling: float  # m_NR [kg]
    mass_rolling: float  # m_R [kg]
    half_width: float  # HW, half of the body width [m]
    front_overhang: float  # body ahead of the front axle [m]
    rear_overhang: float  # body behind the rear axle [m]
    max_steering_wheel_angle: float  # steering lock at the steering wheel [rad]


class VehicleState(NamedTuple):
    """Pose in the global frame and motion in the body frame (ISO 8855, z up)."""

    X: float  # global position along the road [m]
    Y: float  # global lateral position, left positive [m]
    heading: float  # psi, counter-clockwise from X [rad]
    vx: float  # longitudinal velocity, body frame [m/s]
    vy: float  # lateral velocity, body frame [m/s]
    yaw_rate: float  # omega_z [rad/s]
    roll_rate: float  # omega_x [rad/s]
    roll_angle: float  # phi, positive = right side down [rad]


class ContactGeometry(NamedTuple):
    """Where and how two bodies touch: points in each body frame, the normal and the angle."""

    target_x: float  # contact point on the target, target frame [m]
    target_y: float
    target_z: float  # height above the target's CG [m]
    pursuer_x: float  # contact point on the pursuer, pursuer frame [m]
    pursuer_y: float
    pursuer_z: float  # height above the pursuer's CG [m]
    gamma: float  # Gamma, normal angle in the target frame, pursuer -> target [rad]
    theta2: float  # theta_2 = psi_2 - psi_1 [rad]


class ImpactCoefficients(NamedTuple):
    """What the collision model takes as known (Eqs. 11-12) and the window length."""

    restitution: float  # e [-]
    tangential_ratio: float  # mu = Pt/Pn [-]
    duration: float  # Delta t [s]; 0 is the impulsive limit


class ModelOptions(NamedTuple):
    """Road and modelling choices shared by the vehicle and collision models."""

    road_friction: float  # mu_R [-]
    slip_model: int  # SLIP_BOUNDED or SLIP_PAPER (tires.py)
    collision_model: int  # CONSISTENT or PAPER_LITERAL (impact.py)
    impact_tire_law: int  # LINEAR_INCREMENT or SATURATED (impact.py)


def total_mass(params: VehicleParams) -> float:
    """M = m_R + m_NR [kg]."""
    return params.mass_rolling + params.mass_nonrolling
