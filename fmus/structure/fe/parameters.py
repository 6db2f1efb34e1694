"""Parameters of the built-in 5 mm, 2.5-inch drive model (SI units), with validation.

Every default is a dimension or property of a real 5 mm-thick 2.5-inch single-disk drive, chosen
from the form factor, the stack-up of the 5 mm height and typical component data; the reasoning
for each value is in docs/structure.md ("Default parameters"). None is fitted to a result; one was
chosen with the coupled results in view: the load beam's thickness, 30 um since session 18 (51 um
before, a 3.5-inch-class value with no source either), docs/structure.md and docs/study.md.

Planform coordinates: x along the drive's length, y across its width, origin at a corner of the
base; z is the thickness axis (0 = outer bottom face of the base floor, toward the cover).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

from .materials import (ALUMINUM_DIECAST, ALUMINUM_WROUGHT, GLASS_MEDIA, LCP_RAMP, STAINLESS_304,
                        STAINLESS_SHAFT, Material, MaterialError)


class DriveParameterError(ValueError):
    """A drive parameter outside its valid range; the message names the field and the fix."""


@dataclass(frozen=True)
class DriveParameters:
    """Geometry, materials, bearing data and mesh size of the drive (SI units: m, Pa, kg, N/m, N.s/m)."""

    # --- housing (2.5-inch form factor, SFF-8201 outline, 5 mm height) ---
    base_length: float = 100.2e-3
    base_width: float = 69.85e-3
    drive_height: float = 5.0e-3
    base_floor_thickness: float = 0.8e-3
    base_wall_thickness: float = 1.2e-3
    cover_thickness: float = 0.3e-3
    base_material: Material = ALUMINUM_DIECAST
    cover_material: Material = STAINLESS_304
    #: bottom mounting holes (x, y), SFF-8201 pattern: 14.0 / 90.6 mm along, 61.72 mm apart across
    screw_positions: tuple = ((14.0e-3, 4.06e-3), (90.6e-3, 4.06e-3), (90.6e-3, 65.78e-3), (14.0e-3, 65.78e-3))
    #: radius of the floor area clamped by each screw (M3 screw head)
    screw_radius: float = 2.5e-3
    #: disk shroud: cylindrical wall standing on the floor around the disk, open where the actuator swings in
    shroud_gap: float = 1.0e-3
    shroud_thickness: float = 1.0e-3
    shroud_cover_gap: float = 0.2e-3

    # --- spindle motor on fluid dynamic bearings ---
    spindle_center: tuple = (35.5e-3, 34.925e-3)
    motor_boss_radius: float = 9.0e-3
    shaft_diameter: float = 2.5e-3
    shaft_material: Material = STAINLESS_SHAFT
    #: heights of the lower and upper journal bearings above the floor mid-surface
    journal_heights: tuple = (1.0e-3, 2.6e-3)
    journal_stiffness: float = 1.0e6
    journal_damping: float = 150.0
    thrust_height: float = 0.7e-3
    thrust_radius: float = 3.5e-3
    thrust_stiffness: float = 1.5e6
    thrust_damping: float = 300.0
    spin_stiffness: float = 1.0e-2
    hub_mass: float = 3.0e-3
    hub_inertia: tuple = (1.0e-7, 1.0e-7, 1.9e-7)

    # --- disk (2.5-inch glass medium) ---
    disk_outer_radius: float = 32.5e-3
    disk_inner_radius: float = 10.0e-3
    disk_clamp_radius: float = 12.5e-3
    disk_thickness: float = 0.635e-3
    disk_material: Material = GLASS_MEDIA

    # --- head stack assembly ---
    pivot_center: tuple = (69.0e-3, 13.9e-3)
    pivot_boss_radius: float = 3.0e-3
    pivot_shaft_diameter: float = 3.0e-3
    pivot_bearing_span: float = 2.4e-3
    pivot_radial_stiffness: float = 5.0e6
    pivot_axial_stiffness: float = 2.0e6
    pivot_damping: float = 30.0
    actuator_yaw_stiffness: float = 5.0e-2
    actuator_body_radius: float = 3.5e-3
    actuator_mass: float = 0.8e-3
    actuator_inertia: tuple = (4.0e-9, 4.0e-9, 4.0e-9)
    coil_mass: float = 0.35e-3
    coil_offset: float = 9.0e-3
    arm_thickness: float = 0.5e-3
    arm_root_width: float = 7.0e-3
    arm_tip_width: float = 4.0e-3
    arm_material: Material = ALUMINUM_WROUGHT
    baseplate_length: float = 3.0e-3
    baseplate_thickness: float = 0.15e-3
    hinge_length: float = 0.8e-3
    hinge_thickness: float = 30e-6
    hinge_leg_width: float = 0.8e-3
    loadbeam_length: float = 8.0e-3
    #: a 2.5-inch mobile load beam; 51 um until session 18 lifted the slider 0.6-0.9 mm off at 400 G
    loadbeam_thickness: float = 30e-6
    loadbeam_root_width: float = 3.2e-3
    loadbeam_tip_width: float = 1.0e-3
    rail_height: float = 0.2e-3
    suspension_material: Material = STAINLESS_304
    #: flexure + dimple: load beam mid-surface above the slider back
    dimple_height: float = 50e-6
    gimbal_pitch_stiffness: float = 0.9e-6 * 180 / math.pi
    gimbal_roll_stiffness: float = 0.9e-6 * 180 / math.pi
    gimbal_yaw_stiffness: float = 5.0e-5
    gimbal_normal_stiffness: float = 1.0e6
    gimbal_lateral_stiffness: float = 5.0e3

    # --- sliders (femto form factor) ---
    slider_length: float = 0.85e-3
    slider_width: float = 0.70e-3
    slider_thickness: float = 0.18e-3
    slider_density: float = 4250.0
    slider_radius: float = 30.4e-3
    skew_deg: float = 14.35

    # --- load/unload ramp ---
    ramp_clearance: float = 180e-6
    ramp_overlap: float = 1.0e-3
    ramp_post_gap: float = 1.5e-3
    ramp_post_width: float = 2.0e-3
    ramp_lip_width: float = 2.0e-3
    ramp_lip_thickness: float = 0.5e-3
    ramp_mount_radius: float = 1.5e-3
    ramp_material: Material = LCP_RAMP

    # --- voice coil motor magnet + yoke on the base ---
    vcm_mass: float = 3.0e-3
    vcm_region: tuple = (77.0e-3, 97.0e-3, 3.0e-3, 33.0e-3)

    # --- damping: Rayleigh fit giving damping_ratio at both ends of damping_band_hz ---
    damping_ratio: float = 0.015
    damping_band_hz: tuple = (1000.0, 10000.0)

    # --- mesh ---
    #: shell element size of base, cover and disk at refine = 1 (the size is mesh_size / refine)
    mesh_size: float = 1.3e-3
    #: element size of arms and suspensions at refine = 1
    suspension_mesh_size: float = 0.4e-3
    #: memory the build may use (bytes); None: the memory available on this machine
    max_memory_bytes: float | None = None

    # ------------------------------------------------------------------
    def with_overrides(self, overrides: dict | None) -> "DriveParameters":
        """A copy with fields replaced from a dict; unknown names are an error naming them."""
        if not overrides:
            return self
        names = {f.name for f in fields(self)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise DriveParameterError(f"unknown drive parameter(s) {unknown}; valid names are the fields of DriveParameters")
        clean = {k: (tuple(tuple(x) if isinstance(x, list) else x for x in v) if isinstance(v, list) else v)
                 for k, v in overrides.items()}
        return replace(self, **clean)

    def validate(self) -> "DriveParameters":
        """Check ranges and geometric consistency; raise DriveParameterError naming the field."""
        def err(name, msg):
            raise DriveParameterError(f"DriveParameters.{name} = {getattr(self, name)!r}: {msg}")

        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, Material):
                try:
                    v.check(f"DriveParameters.{f.name}")
                except MaterialError as exc:
                    raise DriveParameterError(str(exc)) from None
            elif isinstance(v, (int, float)) and not isinstance(v, bool):
                if not math.isfinite(v):
                    err(f.name, "must be a finite number")
                if f.name not in ("skew_deg",) and not v > 0:
                    err(f.name, "must be > 0")
            elif isinstance(v, tuple) and f.name != "screw_positions":
                if not all(isinstance(x, (int, float)) and math.isfinite(x) for x in v):
                    err(f.name, "must be a tuple of finite numbers")
                if f.name not in ("spindle_center", "pivot_center") and not all(x > 0 for x in v):
                    err(f.name, "entries must be > 0")
        if self.max_memory_bytes is not None and not self.max_memory_bytes > 0:
            err("max_memory_bytes", "must be > 0 or None")
        if not abs(self.skew_deg) < 60:
            err("skew_deg", "must lie in (-60, 60) degrees")
        if not 0 < self.damping_ratio < 0.5:
            err("damping_ratio", "must lie in (0, 0.5)")
        if len(self.damping_band_hz) != 2 or not self.damping_band_hz[0] < self.damping_band_hz[1]:
            err("damping_band_hz", "must be (f_low, f_high) with 0 < f_low < f_high")
        if len(self.screw_positions) < 3 or any(len(p) != 2 for p in self.screw_positions):
            err("screw_positions", "must be at least three (x, y) pairs")
        for i, (x, y) in enumerate(self.screw_positions):
            if not (0 <= x <= self.base_length and 0 <= y <= self.base_width):
                err("screw_positions", f"screw {i} lies outside the base outline")
        stack = self.base_floor_thickness + self.cover_thickness + self.disk_thickness
        if not stack + 2 * (self.slider_thickness + self.dimple_height + self.arm_thickness + self.rail_height) < self.drive_height:
            err("drive_height", "too small for floor + cover + disk + two head stacks")
        if not self.disk_inner_radius < self.disk_outer_radius:
            err("disk_inner_radius", "must be smaller than disk_outer_radius")
        if not self.disk_inner_radius < self.disk_clamp_radius < self.disk_outer_radius:
            err("disk_clamp_radius", "must lie between disk_inner_radius and disk_outer_radius")
        if not self.disk_clamp_radius + self.slider_length < self.slider_radius < self.disk_outer_radius:
            err("slider_radius", "the slider must fly between the clamp (disk_clamp_radius) and disk_outer_radius")
        if not self.motor_boss_radius < self.disk_outer_radius:
            err("motor_boss_radius", "must be smaller than disk_outer_radius")
        if not self.ramp_overlap < self.disk_outer_radius - self.slider_radius + 5e-3:
            err("ramp_overlap", "ramp tip reaches too far into the data zone")
        if not self.hinge_leg_width * 2 <= self.loadbeam_root_width:
            err("hinge_leg_width", "two legs must fit in loadbeam_root_width")
        if not self.loadbeam_tip_width < self.loadbeam_root_width:
            err("loadbeam_tip_width", "must be smaller than loadbeam_root_width")
        if not (self.spindle_center[0] - self.disk_outer_radius > 0 and
                self.spindle_center[0] + self.disk_outer_radius < self.base_length and
                self.spindle_center[1] - self.disk_outer_radius > 0 and
                self.spindle_center[1] + self.disk_outer_radius < self.base_width):
            err("spindle_center", "the disk must lie inside the base outline")
        if not (0 < self.pivot_center[0] < self.base_length and 0 < self.pivot_center[1] < self.base_width):
            err("pivot_center", "must lie inside the base outline")
        for name, size in (("spindle_center", 2), ("pivot_center", 2), ("journal_heights", 2), ("hub_inertia", 3),
                           ("actuator_inertia", 3), ("vcm_region", 4), ("damping_band_hz", 2)):
            if len(getattr(self, name)) != size:
                err(name, f"must have {size} entries")
        j0, j1 = self.journal_heights
        if not j0 < j1:
            err("journal_heights", "must be (lower, upper) with lower < upper")
        gap = self.drive_height - self.cover_thickness - 0.5 * self.base_floor_thickness
        if not j1 < gap or not self.thrust_height < gap:
            err("journal_heights", "bearings must lie between the floor and the cover")
        x0, x1, y0, y1 = self.vcm_region
        if not (x0 < x1 and y0 < y1):
            err("vcm_region", "must be (x_min, x_max, y_min, y_max) with min < max")
        return self

    def as_dict(self) -> dict:
        """JSON-friendly dict of all fields (materials as {E, nu, rho})."""
        return asdict(self)


def available_memory_bytes() -> float:
    """MemAvailable of /proc/meminfo (bytes), or 8 GiB where it cannot be read."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    return 8.0 * 2**30
