"""Parametric shapes for the 15 categories, at real-world sizes (metres), deterministic from
(category, instance).

Each family draws its proportions (height, radii, wall thickness, profile bulges, handle and spout
geometry, stems, feet, punts) from a generator seeded by the category name and the instance index,
so instance 7 of "Mug" is the same mug on every machine. The fracture seed does not change the
shape: one shape can be broken many ways. Vessel walls are 3-6 mm, thicker than real glass, so
that the fragments stay sturdy under convex decomposition and contact.

The returned solid is expressed in the object frame: origin at its volume centroid, z up along its
axis of revolution (or its standing axis for figures).
"""
from __future__ import annotations

import zlib
from collections.abc import Callable

import manifold3d as mf
import numpy as np

from objects.categories import CATEGORIES
from objects.errors import ObjectError
from objects.geometry import (
    capsule,
    ellipsoid,
    profile_region,
    revolve,
    smooth_profile,
    to_trimesh,
    tube,
    vessel_regions,
)

SHAPE_VERSION = 2  # bump when any family changes: it is part of every cache key


def shape_rng(category: str, instance: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([zlib.crc32(category.encode()), int(instance), 0x5BA9E]))


def _union(parts: list[mf.Manifold]) -> mf.Manifold:
    return mf.Manifold.batch_boolean(parts, mf.OpType.Add) if len(parts) > 1 else parts[0]


def _vessel(
    control: list[tuple[float, float]],
    wall: float,
    *,
    open_top: bool = True,
    floor_z: float | None = None,
    outer_extras: tuple[mf.Manifold, ...] = (),
    cavity_extras: tuple[mf.Manifold, ...] = (),
    punt: tuple[float, float] | None = None,
) -> mf.Manifold:
    """A hollow solid of revolution with walls of thickness `wall`; extras (handles, spouts) are added
    before the cavity (and their bores) is cut, so nothing pokes into the inside."""
    profile = smooth_profile(control)
    region = profile_region(profile)
    if punt is not None:  # (radius, depth): a dome pushed up into the base, as in wine bottles
        radius, depth = punt
        region = region - mf.CrossSection.circle(radius, 32).translate((0.0, depth - radius))
    top_z, top_r = profile[-1]
    outer, cavity = vessel_regions(
        region, wall, top_z, top_r, open_top=open_top, floor_z=wall if floor_z is None else floor_z
    )
    solid = _union([revolve(outer), *outer_extras])
    return solid - _union([revolve(cavity), *cavity_extras])


def _d_handle(rng: np.random.Generator, side: float, radius: float, z_low: float, z_high: float,
              reach: float, thickness: float) -> mf.Manifold:
    """A handle on the +x (side=1) or -x (side=-1) wall: a superelliptic arc from z_low to z_high."""
    squareness = rng.uniform(0.45, 1.0)
    angles = np.linspace(-np.pi / 2, np.pi / 2, 11)
    c = np.cos(angles)
    s = np.sin(angles)
    x = radius - 0.6 * thickness + reach * np.abs(c) ** squareness
    z = 0.5 * (z_low + z_high) + 0.5 * (z_high - z_low) * np.sign(s) * np.abs(s) ** squareness
    pts = np.column_stack([side * x, np.zeros_like(x), z])
    return tube(pts, np.full(len(pts), thickness))


def bottle(rng: np.random.Generator) -> mf.Manifold:
    h, r = rng.uniform(0.17, 0.27), rng.uniform(0.028, 0.042)
    neck_r, neck_len, shoulder = rng.uniform(0.011, 0.015), rng.uniform(0.025, 0.05), rng.uniform(0.03, 0.06)
    z_body = h - neck_len - shoulder
    control = [
        (0.0, 0.93 * r), (0.006, r), (0.5 * z_body, r * rng.uniform(0.93, 1.05)), (z_body, r),
        (z_body + 0.5 * shoulder, 0.5 * (r + neck_r) * rng.uniform(1.0, 1.2)), (h - neck_len, neck_r),
        (h - 0.004, neck_r), (h, neck_r * 1.12),
    ]
    return _vessel(control, rng.uniform(0.0035, 0.005))


def beer_bottle(rng: np.random.Generator) -> mf.Manifold:
    h, r = rng.uniform(0.19, 0.25), rng.uniform(0.027, 0.033)
    neck_r, neck_len, shoulder = rng.uniform(0.0105, 0.0125), rng.uniform(0.05, 0.08), rng.uniform(0.035, 0.06)
    z_body = h - neck_len - shoulder
    control = [
        (0.0, 0.94 * r), (0.005, r), (z_body, r), (z_body + 0.6 * shoulder, 0.55 * (r + neck_r)),
        (h - neck_len, neck_r * 1.08), (h - 0.008, neck_r), (h - 0.004, neck_r + 0.0025), (h, neck_r + 0.0018),
    ]
    return _vessel(control, rng.uniform(0.0035, 0.0045))


def wine_bottle(rng: np.random.Generator) -> mf.Manifold:
    h, r = rng.uniform(0.27, 0.30), rng.uniform(0.034, 0.040)
    neck_r, neck_len, shoulder = rng.uniform(0.0115, 0.013), rng.uniform(0.07, 0.09), rng.uniform(0.03, 0.065)
    z_body = h - neck_len - shoulder
    control = [
        (0.0, 0.95 * r), (0.006, r), (z_body, r), (z_body + 0.5 * shoulder, 0.5 * (r + neck_r) * 1.15),
        (h - neck_len, neck_r * 1.05), (h - 0.01, neck_r), (h - 0.006, neck_r + 0.002), (h, neck_r + 0.0015),
    ]
    punt = (rng.uniform(0.022, 0.028), rng.uniform(0.008, 0.016))
    return _vessel(control, 0.004, punt=punt, floor_z=punt[1] + 0.004)


def drink_bottle(rng: np.random.Generator) -> mf.Manifold:
    h, r = rng.uniform(0.17, 0.24), rng.uniform(0.032, 0.038)
    waist = r * rng.uniform(0.8, 0.9)
    mouth = rng.uniform(0.018, 0.024)
    control = [
        (0.0, 0.95 * r), (0.008, r), (0.3 * h, r), (0.55 * h, waist), (0.75 * h, r * rng.uniform(0.95, 1.02)),
        (h - 0.03, 0.5 * (r + mouth) * 1.1), (h - 0.016, mouth), (h, mouth),
    ]
    return _vessel(control, rng.uniform(0.003, 0.004))


def pill_bottle(rng: np.random.Generator) -> mf.Manifold:
    h, r = rng.uniform(0.065, 0.11), rng.uniform(0.02, 0.032)
    neck = r * rng.uniform(0.8, 0.9)
    control = [
        (0.0, 0.96 * r), (0.004, r), (h - 0.022, r), (h - 0.014, neck), (h - 0.009, neck + 0.0018),
        (h - 0.006, neck), (h, neck),
    ]
    return _vessel(control, rng.uniform(0.0028, 0.0035))


def bowl(rng: np.random.Generator) -> mf.Manifold:
    h, rim = rng.uniform(0.05, 0.085), rng.uniform(0.06, 0.085)
    foot_r, foot_h, p = rim * rng.uniform(0.3, 0.45), rng.uniform(0.006, 0.01), rng.uniform(0.45, 0.8)
    zs = np.linspace(foot_h, h, 6)
    control = [(0.0, foot_r), (foot_h * 0.6, foot_r), (foot_h, foot_r * 1.05)] + [
        (z, foot_r + (rim - foot_r) * ((z - foot_h) / (h - foot_h)) ** p) for z in zs[1:]
    ]
    wall = rng.uniform(0.004, 0.006)
    return _vessel(control, wall, floor_z=foot_h + wall)


def mug(rng: np.random.Generator) -> mf.Manifold:
    h, r = rng.uniform(0.08, 0.115), rng.uniform(0.034, 0.046)
    wall = rng.uniform(0.004, 0.006)
    control = [(0.0, 0.95 * r), (0.005, r), (0.5 * h, r * rng.uniform(0.97, 1.08)), (h, r * rng.uniform(0.95, 1.08))]
    handle = _d_handle(rng, 1.0, r, rng.uniform(0.18, 0.3) * h, rng.uniform(0.72, 0.85) * h,
                       rng.uniform(0.018, 0.03), rng.uniform(0.005, 0.008))
    return _vessel(control, wall, floor_z=1.3 * wall, outer_extras=(handle,))


def cup(rng: np.random.Generator) -> mf.Manifold:
    h, r_bot, r_top = rng.uniform(0.08, 0.13), rng.uniform(0.024, 0.032), rng.uniform(0.034, 0.045)
    control = [(0.0, r_bot), (0.4 * h, r_bot + (r_top - r_bot) * rng.uniform(0.3, 0.5)), (h, r_top)]
    return _vessel(control, rng.uniform(0.003, 0.0045), floor_z=0.005)


def teacup(rng: np.random.Generator) -> mf.Manifold:
    h, r_top, r_bot = rng.uniform(0.05, 0.07), rng.uniform(0.04, 0.05), rng.uniform(0.02, 0.026)
    foot = 0.005
    control = [
        (0.0, r_bot), (foot, r_bot * 0.92), (0.35 * h, 0.5 * (r_top + r_bot) * rng.uniform(1.05, 1.2)),
        (0.8 * h, r_top * 0.97), (h, r_top * rng.uniform(1.0, 1.06)),
    ]
    handle = _d_handle(rng, 1.0, 0.5 * (r_top + r_bot) * 1.05, 0.3 * h, 0.85 * h,
                       rng.uniform(0.012, 0.018), rng.uniform(0.0035, 0.0045))
    return _vessel(control, 0.0035, floor_z=foot + 0.0035, outer_extras=(handle,))


def teapot(rng: np.random.Generator) -> mf.Manifold:
    hb, r = rng.uniform(0.085, 0.115), rng.uniform(0.052, 0.07)
    lid_r, lid_h = r * rng.uniform(0.35, 0.5), rng.uniform(0.012, 0.02)
    wall = rng.uniform(0.004, 0.005)
    control = [
        (0.0, 0.62 * r), (0.004, 0.66 * r), (0.45 * hb, r), (0.85 * hb, 0.5 * (r + lid_r) * 1.1), (hb, lid_r),
        (hb + 0.6 * lid_h, lid_r * 0.75), (hb + lid_h, 0.009), (hb + lid_h + 0.012, 0.007),
    ]
    s_from = np.array([0.6 * r, 0.0, 0.3 * hb])
    s_tip = np.array([r + rng.uniform(0.035, 0.055), 0.0, hb * rng.uniform(0.95, 1.1)])
    s_mid = 0.5 * (s_from + s_tip) + np.array([0.01, 0.0, -0.01])
    spout_pts = np.array([s_from, s_mid, s_tip])
    r0, r1 = rng.uniform(0.012, 0.016), rng.uniform(0.006, 0.008)
    spout = tube(spout_pts, np.array([r0, 0.5 * (r0 + r1), r1]))
    bore_pts = np.vstack([spout_pts[:1] - [0.01, 0.0, 0.0], spout_pts, s_tip + 0.02 * (s_tip - s_mid) / np.linalg.norm(s_tip - s_mid)])
    bore = tube(bore_pts, np.array([r0 - 0.004, r0 - 0.004, 0.5 * (r0 + r1) - 0.004, r1 - 0.0035, r1 - 0.0035]))
    handle = _d_handle(rng, -1.0, 0.9 * r, 0.25 * hb, 0.9 * hb, rng.uniform(0.025, 0.035), rng.uniform(0.006, 0.008))
    return _vessel(control, wall, open_top=False, outer_extras=(spout, handle), cavity_extras=(bore,))


def vase(rng: np.random.Generator) -> mf.Manifold:
    h = rng.uniform(0.15, 0.28)
    base, neck = rng.uniform(0.03, 0.05), rng.uniform(0.018, 0.03)
    neck_z = h * rng.uniform(0.78, 0.88)
    control = [(0.0, base), (0.006, base * 1.03)]
    for z in np.linspace(0.2, 0.6, int(rng.integers(2, 4))) * h:
        control.append((float(z), rng.uniform(0.028, 0.07)))
    control += [(neck_z, neck), (h - 0.01, neck * rng.uniform(1.0, 1.2)), (h, neck * rng.uniform(1.15, 1.5))]
    return _vessel(control, rng.uniform(0.004, 0.005), floor_z=0.007)


def wine_glass(rng: np.random.Generator) -> mf.Manifold:
    h = rng.uniform(0.15, 0.22)
    foot_r, stem_r = rng.uniform(0.03, 0.04), rng.uniform(0.0045, 0.006)
    stem_top = h * rng.uniform(0.35, 0.5)
    bowl_r = rng.uniform(0.035, 0.045)
    control = [
        (0.0, foot_r), (0.004, foot_r * 0.9), (0.009, stem_r * 1.8), (0.016, stem_r), (stem_top, stem_r),
        (stem_top + 0.012, stem_r * 3.0), (stem_top + 0.45 * (h - stem_top), bowl_r),
        (stem_top + 0.8 * (h - stem_top), bowl_r * rng.uniform(0.97, 1.0)), (h, bowl_r * rng.uniform(0.8, 0.95)),
    ]
    return _vessel(control, 0.003, floor_z=stem_top + 0.008)


def drinking_utensil(rng: np.random.Generator) -> mf.Manifold:
    """A jug/pitcher: waisted body, a pouring spout at the rim, a big handle opposite."""
    h, r = rng.uniform(0.12, 0.19), rng.uniform(0.04, 0.052)
    wall = rng.uniform(0.004, 0.005)
    rim = r * rng.uniform(0.9, 1.02)
    control = [(0.0, 0.95 * r), (0.006, r), (0.35 * h, r * rng.uniform(1.0, 1.08)), (0.7 * h, r * rng.uniform(0.8, 0.9)), (h, rim)]
    lip_from = np.array([rim - 0.012, 0.0, h - 0.03])
    lip_to = np.array([rim + rng.uniform(0.012, 0.02), 0.0, h + 0.004])
    lip = tube(np.array([lip_from, lip_to]), np.array([0.014, 0.008]))
    lip_bore = tube(np.array([lip_from - [0.01, 0.0, 0.0], lip_to + (lip_to - lip_from) * 0.3]), np.array([0.010, 0.0045]))
    handle = _d_handle(rng, -1.0, 0.95 * r, 0.3 * h, 0.9 * h, rng.uniform(0.025, 0.035), rng.uniform(0.006, 0.008))
    return _vessel(control, wall, floor_z=1.3 * wall, outer_extras=(lip, handle), cavity_extras=(lip_bore,))


def statue(rng: np.random.Generator) -> mf.Manifold:
    """A figure on a pedestal: a leaning, tapering torso, a head, two arms; solid."""
    ped_h = rng.uniform(0.015, 0.03)
    ped_w = rng.uniform(0.05, 0.07)
    if rng.random() < 0.5:
        pedestal = mf.Manifold.cube((ped_w, ped_w * rng.uniform(0.7, 1.0), ped_h)).translate((-ped_w / 2, -ped_w * 0.4, 0.0))
    else:
        pedestal = mf.Manifold.cylinder(ped_h, ped_w / 2, ped_w / 2 * rng.uniform(0.85, 1.0), 40)
    body_h = rng.uniform(0.09, 0.17)
    lean = rng.uniform(-0.15, 0.15, size=2) * body_h
    ts = np.linspace(0.0, 1.0, 5)
    spine = np.column_stack([lean[0] * ts**2, lean[1] * ts**2, ped_h + 0.005 + body_h * ts])
    r_hip, r_chest = rng.uniform(0.017, 0.026), rng.uniform(0.015, 0.024)
    radii = np.array([r_hip * 1.1, r_hip, 0.5 * (r_hip + r_chest) * 0.85, r_chest, r_chest * 0.55])
    torso = tube(spine, radii, 20)
    head_r = rng.uniform(0.013, 0.019)
    neck_top = spine[-1]
    head = mf.Manifold.sphere(head_r, 24).translate(tuple(neck_top + [0.0, 0.0, head_r * 0.9]))
    shoulders = spine[3]
    arms = []
    for side in (-1.0, 1.0):
        sh = shoulders + [side * r_chest * 0.8, 0.0, 0.0]
        raise_arm = rng.random() < 0.3
        hand = sh + [side * rng.uniform(0.015, 0.035), rng.uniform(-0.02, 0.02),
                     rng.uniform(0.02, 0.05) if raise_arm else -rng.uniform(0.04, 0.07)]
        arms.append(capsule(sh, hand, rng.uniform(0.0055, 0.0075)))
    return _union([pedestal, torso, head, *arms])


def toy_figure(rng: np.random.Generator) -> mf.Manifold:
    """A chunky toy: two legs, a round body, arms, a big head, sometimes ears or a hat; solid."""
    leg_r, leg_len = rng.uniform(0.009, 0.012), rng.uniform(0.022, 0.038)
    gap = rng.uniform(0.008, 0.014)
    legs = [capsule(np.array([s * gap, 0.0, leg_r]), np.array([s * gap, 0.0, leg_r + leg_len]), leg_r) for s in (-1, 1)]
    body_r = (rng.uniform(0.02, 0.03), rng.uniform(0.016, 0.024), rng.uniform(0.022, 0.034))
    body_c = (0.0, 0.0, leg_r + leg_len + body_r[2] * 0.7)
    body = ellipsoid(body_c, body_r)
    head_r = rng.uniform(0.017, 0.026)
    head_c = np.array([0.0, 0.0, body_c[2] + body_r[2] * 0.85 + head_r * 0.85])
    head = mf.Manifold.sphere(head_r, 24).translate(tuple(head_c))
    arms = []
    for s in (-1.0, 1.0):
        sh = np.array([s * body_r[0] * 0.85, 0.0, body_c[2] + body_r[2] * 0.35])
        hand = sh + [s * rng.uniform(0.012, 0.025), rng.uniform(-0.01, 0.015), rng.uniform(-0.03, 0.01)]
        arms.append(capsule(sh, hand, rng.uniform(0.006, 0.008)))
    extras = []
    if rng.random() < 0.5:
        for s in (-1.0, 1.0):
            ear = head_c + [s * head_r * 0.75, 0.0, head_r * 0.7]
            extras.append(mf.Manifold.sphere(head_r * rng.uniform(0.3, 0.45), 16).translate(tuple(ear)))
    else:
        hat_h = rng.uniform(0.008, 0.02)
        extras.append(mf.Manifold.cylinder(hat_h, head_r * rng.uniform(0.6, 0.9), head_r * 0.5, 32)
                      .translate(tuple(head_c + [0.0, 0.0, head_r * 0.75])))
    return _union([*legs, body, head, *arms, *extras])


FAMILIES: dict[str, Callable[[np.random.Generator], mf.Manifold]] = {
    "BeerBottle": beer_bottle, "Bottle": bottle, "Bowl": bowl, "Mug": mug, "PillBottle": pill_bottle,
    "Statue": statue, "Teapot": teapot, "ToyFigure": toy_figure, "Vase": vase, "WineGlass": wine_glass,
    "Cup": cup, "DrinkBottle": drink_bottle, "DrinkingUtensil": drinking_utensil, "Teacup": teacup,
    "WineBottle": wine_bottle,
}
assert set(FAMILIES) == set(CATEGORIES)


def check_category(category: str) -> None:
    if category not in FAMILIES:
        raise ObjectError(f"unknown object category {category!r}; known categories: {', '.join(CATEGORIES)}")


def centred(solid: mf.Manifold) -> mf.Manifold:
    """Translate a solid so that its volume centroid is the origin."""
    centroid = to_trimesh(solid).center_mass
    return solid.translate(tuple(-float(c) for c in centroid))


def make_shape(category: str, instance: int) -> mf.Manifold:
    """The unbroken solid of instance `instance` of `category`, in its object frame."""
    check_category(category)
    if instance < 0:
        raise ObjectError(f"object instance must be >= 0, got {instance} for category {category!r}")
    solid = FAMILIES[category](shape_rng(category, instance))
    parts = solid.decompose()
    if len(parts) != 1 or solid.status() != mf.Error.NoError:
        raise ObjectError(f"{category} instance {instance}: the generated shape is not one solid ({len(parts)} parts)")
    return centred(solid).as_original()
