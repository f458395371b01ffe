"""A collision of two cars for ``pitsim crash``: each car's body and its state at first
contact (the columns of pitsim/validation/staged_tests.csv), the road and the length of the
run. Every field is named with its unit, as the case table's column is."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from pitsim.config.model import ConfigModel

__all__ = ["CRASH_CARS", "CrashCar", "CrashCase", "Wheels"]

Wheels = Literal["rolling", "braked", "locked"]
CRASH_CARS = ("v1", "v2")  # the case table's prefixes of car 1 and car 2


class CrashCar(ConfigModel):
    """One car of a collision: its body (the big sedan of Table 1 scaled to this mass, yaw
    inertia and size: pitsim.crash.crash_vehicle) and its state at first contact."""

    name: str = Field("", description="what the car is")
    mass_kg: float = Field(ge=300, le=10_000, description="mass")
    yaw_inertia_kg_m2: float = Field(gt=0, le=1e6, description="yaw inertia I_zz")
    cg_to_front_m: float = Field(gt=0, le=8, description="CG to the front of the body")
    cg_to_rear_m: float = Field(gt=0, le=8, description="CG to the rear of the body")
    width_m: float = Field(ge=1.2, le=2.6, description="body width")
    wheelbase_m: float = Field(ge=1.5, le=6, description="wheelbase")
    cg_to_front_axle_m: float = Field(gt=0, le=6, description="CG to the front axle, a")
    x_m: float = Field(ge=-1e4, le=1e4, description="CG at first contact, ground x")
    y_m: float = Field(ge=-1e4, le=1e4, description="CG at first contact, ground y")
    heading_deg: float = Field(ge=-720, le=720, description=(
        "heading, counter-clockwise from ground x; the car moves along it"))
    speed_m_s: float = Field(ge=0, le=70, description="speed at first contact")
    yaw_rate_deg_s: float = Field(0.0, ge=-720, le=720, description=(
        "yaw rate at first contact, counter-clockwise"))
    wheels: Wheels = Field("rolling", description=(
        "after first contact: rolling (rolling resistance only), braked (brake_m_s2), "
        "locked (every wheel slides)"))
    brake_m_s2: float | None = Field(None, ge=0, le=30, description=(
        "braked: the brakes' deceleration demand"))

    @model_validator(mode="after")
    def _consistent(self) -> CrashCar:
        if self.cg_to_front_axle_m >= self.wheelbase_m:
            raise ValueError(f"cg_to_front_axle_m = {self.cg_to_front_axle_m:g} m must be "
                             f"shorter than wheelbase_m = {self.wheelbase_m:g} m")
        if self.cg_to_front_m < self.cg_to_front_axle_m:
            raise ValueError(f"cg_to_front_m = {self.cg_to_front_m:g} m puts the front of "
                             f"the body behind the front axle ({self.cg_to_front_axle_m:g} m)")
        rear_axle = self.wheelbase_m - self.cg_to_front_axle_m
        if self.cg_to_rear_m < rear_axle:
            raise ValueError(f"cg_to_rear_m = {self.cg_to_rear_m:g} m puts the rear of the "
                             f"body ahead of the rear axle ({rear_axle:g} m behind the CG)")
        if (self.wheels == "braked") != (self.brake_m_s2 is not None):
            raise ValueError("brake_m_s2 is given with wheels = 'braked' and only then")
        return self


class CrashCase(ConfigModel):
    """One collision: both cars, the road and the run (ground frame x, y; headings
    counter-clockwise)."""

    case_id: str = Field("crash", min_length=1, description="the case's name")
    road_friction: float = Field(0.8, gt=0, le=1.5, description="road adhesion mu_R")
    window_start_s: float | None = Field(None, ge=0, le=60, description=(
        "start of the window after first contact over which the ref_v2_* motion is a mean"))
    window_end_s: float | None = Field(None, ge=0, le=60, description="end of that window")
    duration_s: float = Field(30.0, gt=0, le=600, description=(
        "the run's cap after first contact (it ends earlier once both cars are at rest)"))
    restitution: float | None = Field(None, ge=0, le=1, description=(
        "restitution e of every contact the collision model solves; absent: the impact "
        "rule's e (pitsim.crash.IMPACT_RULE)"))
    v1: CrashCar
    v2: CrashCar

    @model_validator(mode="after")
    def _window(self) -> CrashCase:
        given = (self.window_start_s is None, self.window_end_s is None)
        if given[0] != given[1]:
            raise ValueError("give window_start_s and window_end_s together")
        if self.window_start_s is not None and not \
                self.window_start_s < self.window_end_s <= self.duration_s:
            raise ValueError(f"the window {self.window_start_s:g}-{self.window_end_s:g} s "
                             f"must rise and end within duration_s = {self.duration_s:g} s")
        return self
