"""The eight built-in reference tools: hammer, mallet, screwdriver, spoon, ladle, spatula, rake, squeegee.

Sizes follow common household and workshop tools (defaults) with ranges that still make a sensible tool
(``random_*`` bounds: the proportions drawn for tests and benchmarks). Frame: handle along +z from its butt
at the origin, head / blade / scoop beyond the handle's top end, x along the head's or blade's width.
Each builder returns closed bodies labelled 0 (the grasp part) or 1; bodies overlap where parts join.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ._shapes import box, cylinder, rod, round_rod, shell_cap, transformed
from .library import Param, ToolSpec, register_tool

HANDLE, HEAD = 0, 1
X = np.array([1.0, 0.0, 0.0])
Y = np.array([0.0, 1.0, 0.0])
Z = np.array([0.0, 0.0, 1.0])
ORIGIN = np.zeros(3)


def _hammer(p: Mapping[str, float], e: float):
    top, h = p["length"], p["head_height"]
    head = box((0.0, 0.0, top - 0.5 * h), (p["head_length"], p["head_thickness"], h), max_edge=e)
    # The handle fills the head's eye up to three quarters of its height; it narrows towards the head.
    w, t = p["handle_width"], p["handle_thickness"]
    handle = rod(ORIGIN, (0, 0, top - 0.25 * h), [(0, w, t), (1, 0.85 * w, 0.9 * t)], max_edge=e)
    return [(handle, HANDLE), (head, HEAD)]


def _hammer_check(p):
    if p["head_height"] > p["length"] / 3:
        return f"head_height {p['head_height']:g} m must be at most a third of length {p['length']:g} m"
    if 0.9 * p["handle_thickness"] >= p["head_thickness"] or 0.85 * p["handle_width"] >= p["head_length"]:
        return (
            "the handle's end must fit in the head (thinner than head_thickness, narrower than head_length)"
        )
    return None


def _mallet(p, e):
    centre = p["length"] - p["head_radius"]
    head = cylinder((0.0, 0.0, centre), X, radius=p["head_radius"], length=p["head_length"], max_edge=e)
    handle = round_rod(ORIGIN, (0, 0, centre), p["handle_radius"], max_edge=e)
    return [(handle, HANDLE), (head, HEAD)]


def _mallet_check(p):
    if p["handle_radius"] >= 0.8 * p["head_radius"]:
        return "handle_radius must be below 0.8 head_radius"
    if 2 * p["head_radius"] > 0.5 * p["length"] or p["handle_radius"] * 2 >= p["head_length"]:
        return "the head must be shorter than half the length and longer than the handle is thick"
    return None


def _screwdriver(p, e):
    top, r = p["handle_length"], p["blade_radius"]
    handle = round_rod(
        ORIGIN, (0, 0, top), p["handle_radius"], end_radius=0.75 * p["handle_radius"], max_edge=e
    )
    # The shaft's tang reaches 20 mm into the handle; its last 4 radii flatten to a slot tip.
    tang, length = 0.02, p["blade_length"] + 0.02
    flat = 1.0 - 4 * r / length
    blade = rod(
        (0, 0, top - tang),
        (0, 0, top + p["blade_length"]),
        [(0, 2 * r, 2 * r), (flat, 2 * r, 2 * r), (1, 2.2 * r, 0.5 * r)],
        max_edge=e,
    )
    return [(handle, HANDLE), (blade, HEAD)]


def _spoon(p, e):
    overlap = 0.004  # the handle's end lies on the scoop's rim for 4 mm
    w, t = p["handle_width"], p["handle_thickness"]
    handle = rod(
        (0, -0.5 * t, 0), (0, -0.5 * t, p["handle_length"]), [(0, w, t), (1, 0.6 * w, 0.8 * t)], max_edge=e
    )
    rim = (0.0, 0.0, p["handle_length"] - overlap + 0.5 * p["scoop_length"])
    semi_axes = (0.5 * p["scoop_width"], p["scoop_depth"], 0.5 * p["scoop_length"])
    scoop = shell_cap(rim, semi_axes=semi_axes, thickness=p["shell_thickness"], max_edge=e)
    return [(handle, HANDLE), (scoop, HEAD)]


def _shell_check(depth_key: str, width_key: str, neck: float):
    def check(p):
        if p["shell_thickness"] >= p[depth_key] / 3:
            return f"shell_thickness must be below a third of {depth_key}"
        if neck * p["handle_width"] >= p[width_key]:
            return f"the handle's end must be narrower than the {width_key}"
        return None

    return check


def _ladle(p, e):
    top, r, t = p["handle_length"], p["bowl_radius"], p["handle_thickness"]
    # The bowl hangs beyond the handle's end, its rim across the handle; the handle runs 10 mm down the
    # outside of the bowl wall, 0.5 mm into it.
    x = -0.5 * t + 5e-4
    w = p["handle_width"]
    handle = rod((x, 0, 0), (x, 0, top + 0.01), [(0, w, t), (1, w, t)], max_edge=e, across=Y)
    rotation = np.column_stack([X, -Z, Y])  # local y (the rim's normal) -> -z
    bowl = shell_cap(
        (r, 0.0, top),
        semi_axes=(r, p["bowl_depth"], r),
        thickness=p["shell_thickness"],
        rotation=rotation,
        max_edge=e,
    )
    return [(handle, HANDLE), (bowl, HEAD)]


def _ladle_check(p):
    if p["bowl_depth"] > 1.2 * p["bowl_radius"] or p["shell_thickness"] >= p["bowl_depth"] / 3:
        return "bowl_depth must be at most 1.2 bowl_radius and over 3 shell_thickness"
    return None


def _spatula(p, e):
    top, insert = p["handle_length"], 0.012
    w, th = p["handle_width"], p["handle_thickness"]
    handle = rod(ORIGIN, (0, 0, top), [(0, w, th), (1, w, th)], max_edge=e)
    # A trapezoidal plate whose narrow end (the tang) enters the handle, bent by blade_angle about x.
    t, near = p["blade_thickness"], 0.6 * p["handle_width"]
    plate = rod(
        (0, 0, top - insert),
        (0, 0, top + p["blade_length"]),
        [(0, near, t), (1, p["blade_width"], t)],
        max_edge=e,
        rectangular=True,
    )
    a = p["blade_angle"]
    rotation = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    return [(handle, HANDLE), (transformed(plate, rotation, (0, 0, top)), HEAD)]


def _spatula_check(p):
    if p["blade_thickness"] >= 0.5 * p["handle_thickness"] or p["blade_width"] <= p["handle_width"]:
        return "the blade must be thinner than half the handle and wider than it"
    return None


def _rake(p, e):
    top, h = p["handle_length"], p["head_height"]
    bar = box((0, 0, top + 0.5 * h), (p["head_width"], p["head_thickness"], h), max_edge=e)
    handle = round_rod(ORIGIN, (0, 0, top + 0.5 * h), p["handle_radius"], max_edge=e)
    bodies = [(handle, HANDLE), (bar, HEAD)]
    # An even number of tines, at most 45 mm apart, so that none meets the handle; each enters the bar 3 mm.
    count = max(2, 2 * round(p["head_width"] / 0.09))
    spacing = min(0.045, (p["head_width"] - 2 * p["tine_radius"]) / (count - 1))
    y0 = -0.5 * p["head_thickness"] + 0.003
    fine = min(e, 2 * p["tine_radius"])  # tines are thin: tessellate them finer than the rest
    for k in range(count):
        centre = ((k - (count - 1) / 2) * spacing, y0 - 0.5 * p["tine_length"], top + 0.5 * h)
        tine = cylinder(centre, Y, radius=p["tine_radius"], length=p["tine_length"], max_edge=fine)
        bodies.append((tine, HEAD))
    return bodies


def _rake_check(p):
    if 2 * p["tine_radius"] >= p["head_height"] or 2 * p["handle_radius"] >= p["head_width"] / 3:
        return (
            "tines must be thinner than the head is high, and the handle thinner than a third of head_width"
        )
    return None


def _squeegee(p, e):
    top, h = p["handle_length"], p["holder_height"]
    holder = box((0, 0, top + 0.5 * h), (p["blade_width"], p["holder_thickness"], h), max_edge=e)
    lip = 0.005  # the rubber sits 5 mm deep in the holder's slot
    rubber_height = p["rubber_height"] + lip
    rubber = box(
        (0, 0, top + h - lip + 0.5 * rubber_height),
        (0.98 * p["blade_width"], p["rubber_thickness"], rubber_height),
        max_edge=e,
    )
    handle = round_rod(ORIGIN, (0, 0, top + 0.5 * h), p["handle_radius"], max_edge=e)
    return [(handle, HANDLE), (holder, HEAD), (rubber, HEAD)]


def _squeegee_check(p):
    if p["rubber_thickness"] >= p["holder_thickness"] or 2 * p["handle_radius"] >= p["blade_width"] / 3:
        return "rubber must be thinner than the holder, the handle thinner than a third of blade_width"
    return None


def _p(name, default, low, high, rlow, rhigh, doc, unit="m"):
    return Param(name, default, low, high, doc, rlow, rhigh, unit)


SPECS = (
    ToolSpec(
        "hammer",
        ("handle", "head"),
        (
            _p("length", 0.33, 0.15, 0.5, 0.24, 0.42, "butt of the handle to the top of the head"),
            _p("handle_width", 0.032, 0.015, 0.06, 0.025, 0.04, "handle cross-section along the head"),
            _p("handle_thickness", 0.022, 0.01, 0.05, 0.016, 0.026, "handle cross-section across the head"),
            _p("head_length", 0.12, 0.05, 0.25, 0.09, 0.15, "head, face to face (x)"),
            _p("head_height", 0.03, 0.015, 0.08, 0.024, 0.04, "head along the handle (z)"),
            _p("head_thickness", 0.028, 0.015, 0.06, 0.026, 0.036, "head across (y)"),
        ),
        _hammer,
        "A claw-less hammer: an oval handle through the eye of a bar head.",
        check=_hammer_check,
        overall_length=lambda p: p["length"],
    ),
    ToolSpec(
        "mallet",
        ("handle", "head"),
        (
            _p("length", 0.3, 0.15, 0.5, 0.24, 0.38, "butt of the handle to the top of the head"),
            _p("handle_radius", 0.012, 0.005, 0.025, 0.009, 0.015, "round handle"),
            _p("head_length", 0.12, 0.05, 0.25, 0.09, 0.15, "cylindrical head, face to face (x)"),
            _p("head_radius", 0.035, 0.015, 0.07, 0.027, 0.045, "cylindrical head"),
        ),
        _mallet,
        "A mallet: a round handle into a cylindrical head.",
        check=_mallet_check,
        overall_length=lambda p: p["length"],
    ),
    ToolSpec(
        "screwdriver",
        ("handle", "blade"),
        (
            _p("handle_length", 0.1, 0.04, 0.18, 0.07, 0.13, "handle, butt to ferrule"),
            _p("handle_radius", 0.014, 0.006, 0.025, 0.010, 0.018, "handle at its butt (0.75x at its top)"),
            _p("blade_length", 0.1, 0.02, 0.3, 0.05, 0.16, "exposed shaft and tip"),
            _p("blade_radius", 0.003, 0.001, 0.008, 0.002, 0.004, "round shaft"),
        ),
        _screwdriver,
        "A flat-head screwdriver: a round tapered handle and a thin shaft with a slot tip.",
        check=lambda p: (
            "blade_radius must be below half the handle_radius"
            if p["blade_radius"] >= 0.5 * p["handle_radius"]
            else None
        ),
        overall_length=lambda p: p["handle_length"] + p["blade_length"],
    ),
    ToolSpec(
        "spoon",
        ("handle", "scoop"),
        (
            _p("handle_length", 0.13, 0.06, 0.22, 0.1, 0.16, "flat handle, butt to scoop"),
            _p("handle_width", 0.012, 0.005, 0.03, 0.01, 0.016, "handle at its butt (0.6x at the neck)"),
            _p("handle_thickness", 0.004, 0.0015, 0.012, 0.003, 0.006, "handle at its butt"),
            _p("scoop_length", 0.065, 0.03, 0.12, 0.05, 0.08, "scoop rim along the handle"),
            _p("scoop_width", 0.042, 0.02, 0.08, 0.034, 0.05, "scoop rim across"),
            _p("scoop_depth", 0.012, 0.004, 0.03, 0.008, 0.016, "scoop, rim to bottom"),
            _p("shell_thickness", 0.0015, 0.0006, 0.004, 0.001, 0.002, "scoop wall"),
        ),
        _spoon,
        "A spoon: a flat tapered handle ending on the rim of a thin half-ellipsoid scoop.",
        check=_shell_check("scoop_depth", "scoop_width", 0.6),
        overall_length=lambda p: p["handle_length"] - 0.004 + p["scoop_length"],
    ),
    ToolSpec(
        "ladle",
        ("handle", "bowl"),
        (
            _p("handle_length", 0.25, 0.12, 0.45, 0.2, 0.32, "flat handle, butt to the bowl's rim"),
            _p("handle_width", 0.016, 0.006, 0.04, 0.012, 0.022, "handle across"),
            _p("handle_thickness", 0.005, 0.002, 0.015, 0.004, 0.008, "handle, flat side to flat side"),
            _p("bowl_radius", 0.045, 0.02, 0.09, 0.035, 0.06, "bowl rim"),
            _p("bowl_depth", 0.04, 0.01, 0.09, 0.028, 0.05, "bowl, rim to bottom"),
            _p("shell_thickness", 0.0015, 0.0006, 0.004, 0.001, 0.002, "bowl wall"),
        ),
        _ladle,
        "A ladle: a flat handle welded to the outside of a thin hemispherical bowl, rim across the handle.",
        check=_ladle_check,
        overall_length=lambda p: p["handle_length"] + p["bowl_depth"],
    ),
    ToolSpec(
        "spatula",
        ("handle", "blade"),
        (
            _p("handle_length", 0.16, 0.08, 0.3, 0.12, 0.22, "oval handle"),
            _p("handle_width", 0.024, 0.01, 0.045, 0.018, 0.03, "handle across (x)"),
            _p("handle_thickness", 0.016, 0.006, 0.035, 0.012, 0.02, "handle (y)"),
            _p("blade_length", 0.1, 0.04, 0.2, 0.07, 0.13, "blade beyond the handle"),
            _p("blade_width", 0.08, 0.03, 0.16, 0.06, 0.11, "blade at its far edge"),
            _p("blade_thickness", 0.002, 0.0008, 0.006, 0.0015, 0.003, "flat blade"),
            _p("blade_angle", 0.25, 0.0, 0.8, 0.0, 0.45, "bend of the blade about x", unit="rad"),
        ),
        _spatula,
        "A turner: an oval handle and a thin trapezoidal blade, bent by blade_angle.",
        check=_spatula_check,
        overall_length=lambda p: (
            p["handle_length"]
            + p["blade_length"] * np.cos(p["blade_angle"])
            + 0.5 * p["blade_thickness"] * np.sin(p["blade_angle"])
        ),
    ),
    ToolSpec(
        "rake",
        ("handle", "head"),
        (
            _p("handle_length", 1.4, 0.3, 2.0, 1.1, 1.7, "round handle, butt to head"),
            _p("handle_radius", 0.014, 0.008, 0.025, 0.012, 0.017, "round handle"),
            _p("head_width", 0.4, 0.12, 0.8, 0.3, 0.55, "head bar (x)"),
            _p("head_height", 0.03, 0.012, 0.06, 0.022, 0.04, "head bar along the handle (z)"),
            _p("head_thickness", 0.025, 0.01, 0.06, 0.02, 0.03, "head bar (y)"),
            _p("tine_length", 0.07, 0.02, 0.15, 0.05, 0.09, "tines, from the bar (-y)"),
            _p("tine_radius", 0.003, 0.0015, 0.008, 0.0025, 0.004, "round tines"),
        ),
        _rake,
        "A garden rake: a long round handle into a bar with an even row of tines (one body each).",
        check=_rake_check,
        overall_length=lambda p: p["handle_length"] + p["head_height"],
    ),
    ToolSpec(
        "squeegee",
        ("handle", "blade"),
        (
            _p("handle_length", 0.25, 0.08, 1.6, 0.12, 1.3, "round handle, butt to holder"),
            _p("handle_radius", 0.012, 0.006, 0.025, 0.01, 0.016, "round handle"),
            _p("blade_width", 0.35, 0.1, 0.8, 0.25, 0.55, "holder and rubber (x)"),
            _p("holder_height", 0.035, 0.015, 0.08, 0.025, 0.045, "holder along the handle (z)"),
            _p("holder_thickness", 0.02, 0.008, 0.05, 0.015, 0.025, "holder (y)"),
            _p("rubber_height", 0.02, 0.005, 0.05, 0.012, 0.025, "rubber beyond the holder (z)"),
            _p("rubber_thickness", 0.004, 0.001, 0.01, 0.003, 0.006, "rubber (y)"),
        ),
        _squeegee,
        "A squeegee (window or floor): a round handle into a holder bar that grips a rubber strip.",
        check=_squeegee_check,
        overall_length=lambda p: p["handle_length"] + p["holder_height"] + p["rubber_height"],
    ),
)

for _spec in SPECS:
    register_tool(_spec)
