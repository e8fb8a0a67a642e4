#!/usr/bin/env python3
"""Writes the scenario library, sim/scenarios/*.json, from the object builders below.

The JSON files are what the simulator reads (they are embedded into p2a_sim at build time); this
script is how they are authored, so that a mug or a marker is defined once. Run it after an edit:
    python3 sim/scenarios/make_scenarios.py
(`--out DIR` writes the files into DIR instead; sim/scenarios_regenerate_test.py uses it to check
that the committed files are what this script writes.)
World frame W: the robot base, table top at z = 0, workspace x 0.30..0.80, y -0.25..0.25,
z 0..0.30 (metres). Every object frame sits at the object's base, z up.
"""
import argparse
import json
import math
import os

PI = math.pi
# Why the open box's floor is no grasp target (two prompts name it).
FLOOR = "a 6 mm floor inside 8 cm walls: the 5.4 cm fingers do not reach it past the walls"
# Why blades lying on the table are none (sim/graspability finds them flat).
FLAT_BLADE = "a blade lying flat, 2 mm tall: no pad pinches it off the table"
FLAT_SCISSOR_BLADES = "open blades lying flat, 5 mm tall: no pad pinches them off the table"


def vec(x, y, z):
    return {"x": round(x, 6), "y": round(y, 6), "z": round(z, 6)}


def pose(t=(0, 0, 0), rpy=(0, 0, 0)):
    return {"translation": vec(*t), "rpy": vec(*rpy)}


def box(size, t=(0, 0, 0), rpy=(0, 0, 0)):
    return {"pose": pose(t, rpy), "box": {"size": vec(*size)}}


def cyl(radius, length, t=(0, 0, 0), rpy=(0, 0, 0)):
    return {"pose": pose(t, rpy), "cylinder": {"radius": radius, "length": length}}


def cap(radius, length, t=(0, 0, 0), rpy=(0, 0, 0)):
    return {"pose": pose(t, rpy), "capsule": {"radius": radius, "length": length}}


def sph(radius, t=(0, 0, 0)):
    return {"pose": pose(t), "sphere": {"radius": radius}}


def segment(radius, a, b):
    """A capsule from point a to point b (its axis, z, along b - a)."""
    d = [b[i] - a[i] for i in range(3)]
    length = math.sqrt(sum(x * x for x in d))
    mid = [(a[i] + b[i]) / 2 for i in range(3)]
    pitch = math.acos(max(-1.0, min(1.0, d[2] / length)))
    yaw = math.atan2(d[1], d[0])
    return cap(radius, length, mid, (0, pitch, yaw))


COLORS = {
    "red": (0.78, 0.08, 0.07), "blue": (0.1, 0.25, 0.75), "black": (0.07, 0.07, 0.08),
    "white": (0.92, 0.92, 0.9), "yellow": (0.95, 0.8, 0.1), "green": (0.12, 0.55, 0.2),
    "grey": (0.45, 0.46, 0.48), "dark_grey": (0.2, 0.2, 0.22), "silver": (0.74, 0.75, 0.78),
    "orange": (0.95, 0.45, 0.08), "brown": (0.45, 0.28, 0.12), "cardboard": (0.72, 0.56, 0.36),
    "coffee": (0.25, 0.13, 0.05), "wood": (0.76, 0.58, 0.36), "tennis": (0.8, 0.9, 0.2),
    "cream": (0.93, 0.87, 0.7), "teal": (0.1, 0.55, 0.55), "purple": (0.45, 0.2, 0.6),
    "pink": (0.9, 0.5, 0.6), "navy": (0.08, 0.12, 0.35),
}


def color(name):
    r, g, b = COLORS[name]
    return {"r": r, "g": g, "b": b}


def part(name, primitives, col, kind=None, secondary=None, scale=0.0, mass=0.05, friction=0.6):
    p = {"name": name, "primitives": primitives, "color": color(col), "mass": mass,
         "friction": friction}
    if kind:
        p["texture"] = {"kind": "TEXTURE_KIND_" + kind}
        if secondary:
            p["texture"]["secondary"] = color(secondary)
        if scale:
            p["texture"]["scale"] = scale
    return p


def obj(name, category, xy, yaw, parts, z=0.0, roll=0.0, pitch=0.0):
    return {"name": name, "category": category,
            "pose": pose((xy[0], xy[1], z), (roll, pitch, yaw)), "parts": parts}


# ---- object builders -------------------------------------------------------------------------

def mug(name, xy, yaw, col, pattern="STRIPES", secondary="white"):
    h, r = 0.095, 0.04
    handle = [segment(0.007, (0.034, 0, 0.078), (0.066, 0, 0.078)),
              segment(0.007, (0.066, 0, 0.078), (0.066, 0, 0.017)),
              segment(0.007, (0.066, 0, 0.017), (0.034, 0, 0.017))]
    return obj(name, "mug", xy, yaw, [
        part("body", [cyl(r, h, (0, 0, h / 2))], col, pattern, secondary, 0.012, 0.3),
        part("handle", handle, col, "SPECKLE", None, 0.004, 0.03)])


def marker_lying(name, xy, yaw, body_col, cap_col, z=0.0):
    rc = 0.0105
    return obj(name, "marker", xy, yaw, [
        part("body", [cyl(0.009, 0.11, (-0.0175, 0, rc), (0, PI / 2, 0))], body_col, "PRINT",
             "white", 0.003, 0.015),
        part("cap", [cyl(rc, 0.04, (0.05, 0, rc), (0, PI / 2, 0))], cap_col, "STRIPES", "grey",
             0.006, 0.005)], z=z)


def marker_standing(name, xy, body_col, cap_col, base_z=0.01):
    return obj(name, "marker", xy, 0.0, [
        part("body", [cyl(0.009, 0.11, (0, 0, base_z + 0.055))], body_col, "PRINT", "white",
             0.003, 0.015),
        part("cap", [cyl(0.0105, 0.04, (0, 0, base_z + 0.125))], cap_col, "STRIPES", "grey",
             0.006, 0.005)])


def scissors(name, xy, yaw, handle_col):
    z = 0.004
    blades = [box((0.085, 0.011, 0.002), (0.058, 0.003, z), (0, 0, 0.05)),
              box((0.085, 0.011, 0.002), (0.058, -0.003, z - 0.002), (0, 0, -0.05))]
    rings = []
    for side in (1, -1):
        c = (-0.035, side * 0.02, z)
        pts = [(c[0] + 0.016 * math.cos(a * PI / 3), c[1] + 0.013 * math.sin(a * PI / 3), z)
               for a in range(7)]
        rings += [segment(0.0035, pts[i], pts[i + 1]) for i in range(6)]
        rings.append(segment(0.0035, (c[0] + 0.016, c[1] - side * 0.006, z), (0.006, 0, z)))
    return obj(name, "scissors", xy, yaw, [
        part("blades", blades, "silver", "SPECKLE", "grey", 0.003, 0.04),
        part("pivot", [cyl(0.005, 0.009, (0.012, 0, z))], "dark_grey", None, mass=0.005),
        part("handles", rings, handle_col, "SPECKLE", None, 0.005, 0.03)])


def closed_scissors(name, xy, yaw, handle_col):
    """Scissors closed to be handed over: the blades together, the handles pressed into one
    grip. (The open, flat scissors above are 4-7.5 mm tall: the grasp generator finds no grasp
    on their rings, bench/RESULTS.md.)"""
    blades = [box((0.09, 0.012, 0.002), (0.06, 0, 0.001)),
              box((0.09, 0.012, 0.002), (0.06, 0, 0.003))]
    return obj(name, "scissors", xy, yaw, [
        part("blades", blades, "silver", "SPECKLE", "grey", 0.003, 0.04),
        part("pivot", [cyl(0.006, 0.01, (0.012, 0, 0.005))], "dark_grey", None, mass=0.005),
        part("handles", [box((0.075, 0.026, 0.016), (-0.045, 0, 0.008))], handle_col, "SPECKLE",
             None, 0.005, 0.04)])


def knife(name, xy, yaw, handle_col="black", handle_kind="SPECKLE"):
    return obj(name, "knife", xy, yaw, [
        part("blade", [box((0.12, 0.024, 0.002), (0.06, 0, 0.001)),
                       box((0.03, 0.017, 0.002), (0.122, -0.0035, 0.001), (0, 0, 0.25))],
             "silver", "SPECKLE", "grey", 0.002, 0.06),
        part("handle", [box((0.1, 0.022, 0.017), (-0.05, 0, 0.0085))], handle_col, handle_kind,
             None, 0.006, 0.05)])


def screwdriver(name, xy, yaw, handle_col):
    r = 0.014
    return obj(name, "screwdriver", xy, yaw, [
        part("handle", [cyl(r, 0.1, (-0.05, 0, r), (0, PI / 2, 0))], handle_col, "STRIPES",
             "black", 0.008, 0.05),
        part("shaft", [cyl(0.0035, 0.1, (0.05, 0, r), (0, PI / 2, 0))], "silver", None,
             mass=0.02),
        part("tip", [box((0.014, 0.008, 0.002), (0.106, 0, r))], "dark_grey", None, mass=0.002)])


def kettle(name, xy, yaw, col="silver"):
    handle = [segment(0.009, (-0.065, 0, 0.145), (-0.115, 0, 0.145)),
              segment(0.009, (-0.115, 0, 0.145), (-0.115, 0, 0.05)),
              segment(0.009, (-0.115, 0, 0.05), (-0.065, 0, 0.05))]
    return obj(name, "kettle", xy, yaw, [
        part("body", [cyl(0.07, 0.16, (0, 0, 0.08))], col, "SPECKLE", "grey", 0.01, 0.6),
        part("lid", [cyl(0.05, 0.01, (0, 0, 0.165))], "dark_grey", "DOTS", "grey", 0.008, 0.05),
        part("knob", [sph(0.013, (0, 0, 0.178))], "black", None, mass=0.01),
        part("spout", [segment(0.011, (0.05, 0, 0.07), (0.115, 0, 0.14))], col, "SPECKLE", "grey",
             0.005, 0.03),
        part("handle", handle, "black", "SPECKLE", None, 0.004, 0.05)])


def tissue_box(name, xy, yaw):
    return obj(name, "tissue box", xy, yaw, [
        part("box", [box((0.11, 0.11, 0.12), (0, 0, 0.06))], "blue", "PRINT", "white", 0.006,
             0.1),
        part("tissue", [box((0.05, 0.004, 0.035), (0, 0, 0.135), (0, 0.2, 0.3)),
                        box((0.04, 0.004, 0.03), (0.005, 0.008, 0.13), (0.15, -0.25, -0.4))],
             "white", "CLOTH", "cream", 0.002, 0.002)])


def cup(name, xy, yaw, col, lid_col=None, z=0.0, roll=0.0, r=0.035):
    parts = [part("body", [cyl(r, 0.09, (0, 0, 0.045))], col, "PRINT", "white", 0.005, 0.05)]
    if lid_col:
        lid = cyl(round(r + 0.002, 6), 0.008, (0, 0, 0.094))
        parts.append(part("lid", [lid], lid_col, "DOTS", "grey", 0.006, 0.005))
    return obj(name, "cup", xy, yaw, parts, z=z, roll=roll)


def paper(name, xy, yaw):
    return obj(name, "paper", xy, yaw, [
        part("sheet", [box((0.148, 0.21, 0.001), (0, 0, 0.0005))], "white", "PRINT", "black",
             0.003, 0.005)])


def open_box(name, xy, yaw):
    L, W, H, t = 0.16, 0.12, 0.08, 0.006
    walls = [box((L, t, H), (0, W / 2 - t / 2, H / 2)), box((L, t, H), (0, -W / 2 + t / 2, H / 2)),
             box((t, W - 2 * t, H), (L / 2 - t / 2, 0, H / 2)),
             box((t, W - 2 * t, H), (-L / 2 + t / 2, 0, H / 2))]
    return obj(name, "open box", xy, yaw, [
        part("floor", [box((L - 2 * t, W - 2 * t, t), (0, 0, t / 2))], "cardboard", "SPECKLE",
             "brown", 0.01, 0.03),
        part("walls", walls, "cardboard", "PRINT", "brown", 0.008, 0.08)])


def monitor_stand(name, xy, yaw):
    return obj(name, "monitor stand", xy, yaw, [
        part("base", [box((0.18, 0.14, 0.012), (0, 0, 0.006))], "dark_grey", "SPECKLE", "black",
             0.006, 0.8),
        part("post", [box((0.04, 0.03, 0.17), (-0.03, 0, 0.097))], "grey", "STRIPES", "dark_grey",
             0.02, 0.3),
        part("mount", [box((0.012, 0.1, 0.08), (-0.004, 0, 0.2))], "black", "CHECKER",
             "dark_grey", 0.02, 0.2)])


def sponge(name, xy, yaw):
    return obj(name, "sponge", xy, yaw, [
        part("foam", [box((0.09, 0.06, 0.022), (0, 0, 0.011))], "yellow", "SPECKLE", "orange",
             0.004, 0.01),
        part("scrubber", [box((0.09, 0.06, 0.008), (0, 0, 0.026))], "green", "CLOTH", "dark_grey",
             0.002, 0.005)])


def spill(name, xy, yaw):
    return obj(name, "spill", xy, yaw, [
        part("puddle", [cyl(0.05, 0.002, (0, 0, 0.001)), cyl(0.03, 0.002, (0.05, 0.02, 0.001)),
                        cyl(0.022, 0.002, (-0.03, -0.045, 0.001))], "coffee", "SPECKLE", "brown",
             0.01, 0.0)])


def paper_towel(name, xy):
    return obj(name, "paper towel", xy, 0.0, [
        part("roll", [cyl(0.045, 0.14, (0, 0, 0.07))], "white", "CLOTH", "cream", 0.003, 0.1),
        part("core", [cyl(0.018, 0.144, (0, 0, 0.072))], "cardboard", None, mass=0.01)])


def ball(name, xy, r=0.032, col="tennis"):
    return obj(name, "ball", xy, 0.0, [
        part("ball", [sph(r, (0, 0, r))], col, "SPECKLE", "white", 0.01, 0.06)])


def block(name, xy, yaw, s=0.045):
    return obj(name, "block", xy, yaw, [
        part("block", [box((s, s, s), (0, 0, s / 2))], "wood", "WOOD", "brown", 0.01, 0.06)])


def apple(name, xy, r=0.036):
    return obj(name, "apple", xy, 0.0, [
        part("body", [sph(r, (0, 0, r))], "red", "SPECKLE", "orange", 0.01, 0.15),
        part("stem", [cyl(0.003, 0.018, (0, 0, 2 * r + 0.006), (0.2, 0, 0))], "brown", None,
             mass=0.001)])


def bottle(name, xy, col, cap_col, kind="PRINT"):
    return obj(name, "bottle", xy, 0.0, [
        part("body", [cyl(0.03, 0.14, (0, 0, 0.07))], col, kind, "blue", 0.005, 0.4),
        part("neck", [cyl(0.013, 0.035, (0, 0, 0.1575))], col, None, mass=0.01),
        part("cap", [cyl(0.0145, 0.018, (0, 0, 0.184))], cap_col, "STRIPES", "white", 0.003,
             0.005)])


def plate(name, xy):
    return obj(name, "plate", xy, 0.0, [
        part("dish", [cyl(0.1, 0.012, (0, 0, 0.006))], "white", "DOTS", "cream", 0.012, 0.3)])


def bread(name, xy, yaw, z):
    return obj(name, "bread", xy, yaw, [
        part("loaf", [box((0.1, 0.07, 0.02), (0, 0, 0.01))], "cream", "SPECKLE", "brown", 0.004,
             0.04)], z=z)


def spoon(name, xy, yaw):
    return obj(name, "spoon", xy, yaw, [
        part("handle", [cap(0.0045, 0.1, (-0.05, 0, 0.0045), (0, PI / 2, 0))], "silver",
             "SPECKLE", "grey", 0.002, 0.02),
        part("bowl", [cyl(0.018, 0.007, (0.018, 0, 0.0035))], "silver", "SPECKLE", "grey",
             0.002, 0.01)])


def keyboard(name, xy, yaw):
    return obj(name, "keyboard", xy, yaw, [
        part("frame", [box((0.1, 0.28, 0.012), (0, 0, 0.006))], "dark_grey", "SPECKLE", "black",
             0.005, 0.4),
        part("keys", [box((0.085, 0.265, 0.008), (0, 0, 0.016))], "black", "CHECKER", "grey",
             0.0095, 0.1)])


def sticky_notes(name, xy, yaw):
    return obj(name, "sticky notes", xy, yaw, [
        part("pad", [box((0.076, 0.076, 0.014), (0, 0, 0.007))], "yellow", "PRINT", "blue", 0.004,
             0.05)])


def pen_cup(name, xy):
    return obj(name, "pen cup", xy, 0.0, [
        part("cup", [cyl(0.04, 0.1, (0, 0, 0.05))], "dark_grey", "CHECKER", "black", 0.01, 0.15)])


def stapler(name, xy, yaw):
    return obj(name, "stapler", xy, yaw, [
        part("base", [box((0.15, 0.04, 0.012), (0, 0, 0.006))], "black", "SPECKLE", None, 0.005,
             0.15),
        part("top", [box((0.14, 0.035, 0.025), (0.005, 0, 0.0245))], "red", "SPECKLE", "black",
             0.006, 0.15)])


def tape_roll(name, xy):
    return obj(name, "tape", xy, 0.0, [
        part("roll", [cyl(0.04, 0.025, (0, 0, 0.0125))], "cream", "STRIPES", "white", 0.004, 0.05),
        part("core", [cyl(0.028, 0.027, (0, 0, 0.0135))], "cardboard", None, mass=0.005)])


def hammer(name, xy, yaw):
    return obj(name, "hammer", xy, yaw, [
        part("handle", [cyl(0.012, 0.17, (-0.07, 0, 0.014), (0, PI / 2, 0))], "wood", "WOOD",
             "brown", 0.006, 0.15),
        part("head", [box((0.028, 0.1, 0.028), (0.027, 0, 0.014))], "dark_grey", "SPECKLE", "grey",
             0.004, 0.35)])


def soldering_iron(name, xy, yaw):
    r = 0.013
    return obj(name, "soldering iron", xy, yaw, [
        part("handle", [cyl(r, 0.11, (-0.055, 0, r), (0, PI / 2, 0))], "blue", "STRIPES", "black",
             0.008, 0.05),
        part("barrel", [cyl(0.005, 0.06, (0.03, 0, r), (0, PI / 2, 0))], "silver", "SPECKLE",
             "grey", 0.002, 0.02),
        part("tip", [cyl(0.0025, 0.025, (0.0725, 0, r), (0, PI / 2, 0))], "dark_grey", None,
             mass=0.002)])


def packing_crate(name, xy, yaw):
    """An open crate, half of its floor under a foam cushion (the +x half)."""
    L, W, H, t = 0.34, 0.26, 0.06, 0.006
    walls = [box((L, t, H), (0, W / 2 - t / 2, H / 2)), box((L, t, H), (0, -W / 2 + t / 2, H / 2)),
             box((t, W - 2 * t, H), (L / 2 - t / 2, 0, H / 2)),
             box((t, W - 2 * t, H), (-L / 2 + t / 2, 0, H / 2))]
    cl = 0.18
    return obj(name, "crate", xy, yaw, [
        part("floor", [box((L - 2 * t, W - 2 * t, t), (0, 0, t / 2))], "cardboard", "SPECKLE",
             "brown", 0.01, 0.1),
        part("walls", walls, "cardboard", "PRINT", "brown", 0.008, 0.2),
        part("cushion", [box((cl, W - 2 * t, 0.012), (L / 2 - t - cl / 2, 0, t + 0.006))],
             "green", "CLOTH", "dark_grey", 0.003, 0.02)])


def coaster(name, xy, r=0.07):
    return obj(name, "coaster", xy, 0.0, [
        part("top", [cyl(r, 0.005, (0, 0, 0.0025))], "brown", "CLOTH", "cream", 0.003, 0.02)])


# ---- object builders of the tuning split's precise-grasp scenes (craft_table, kitchen_counter):
# small parts on larger bodies, look-alikes side by side, long thin handles, handles lying low.

def pencil(name, xy, yaw, col):
    """A carpenter's pencil lying flat along x, 1.2 cm wide and 7 mm thick: its sharpened tip at
    +x."""
    L, w, t = 0.16, 0.012, 0.007
    return obj(name, "pencil", xy, yaw, [
        part("body", [box((L, w, t), (0, 0, t / 2))], col, "SPECKLE", None, 0.003, 0.007),
        part("tip", [box((0.014, 0.009, 0.004), (L / 2 + 0.007, 0, t / 2))], "cream", None,
             mass=0.0005)])


def side_by_side(a_xy, yaw, gap, stagger):
    """Where an object goes beside one at a_xy, both lying along yaw: gap (centre to centre) to
    its left (+90 degrees from yaw), stagger further along yaw."""
    c, s = math.cos(yaw), math.sin(yaw)
    return (a_xy[0] + stagger * c - gap * s, a_xy[1] + stagger * s + gap * c)


def flat_file(name, xy, yaw):
    """A flat file lying along x: a wooden handle 2.2 cm across at -x, a tang down to the
    4.5 mm blade flat on the table at +x."""
    r = 0.011
    return obj(name, "file", xy, yaw, [
        part("handle", [cyl(r, 0.1, (-0.05, 0, r), (0, PI / 2, 0))], "wood", "WOOD", "brown",
             0.006, 0.04),
        part("blade", [segment(0.003, (0.0, 0, r), (0.022, 0, 0.003)),
                       box((0.14, 0.02, 0.0045), (0.09, 0, 0.00225))], "grey", "STRIPES",
             "dark_grey", 0.002, 0.12, 0.5)])


def glue_bottle(name, xy, col="white", cap_col="orange"):
    """A squeeze bottle of glue standing: a 4.4 cm body, a shoulder, a 1.8 cm nozzle cap."""
    return obj(name, "glue bottle", xy, 0.0, [
        part("body", [cyl(0.022, 0.1, (0, 0, 0.05)), cyl(0.015, 0.01, (0, 0, 0.105))], col,
             "PRINT", cap_col, 0.004, 0.12),
        part("cap", [cyl(0.009, 0.02, (0, 0, 0.12)), cyl(0.0035, 0.012, (0, 0, 0.136))], cap_col,
             "STRIPES", "white", 0.003, 0.005)])


def spray_can(name, xy, col):
    """A can of spray paint, its lid off: a 6.6 cm body 17 cm tall, its 1.8 cm nozzle on top."""
    return obj(name, "spray can", xy, 0.0, [
        part("body", [cyl(0.033, 0.16, (0, 0, 0.08)), cyl(0.025, 0.012, (0, 0, 0.166))], col,
             "PRINT", "white", 0.006, 0.35, 0.5),
        part("nozzle", [cyl(0.009, 0.012, (0, 0, 0.178))], "white", "DOTS", "grey", 0.002,
             0.003)])


def mallet(name, xy, yaw):
    """A wooden mallet lying on its 6 cm head (at +x), its handle sloping down to the table along
    -x: 2.2 cm across, 2 cm over the table at the head, 0.5 mm at the far end."""
    return obj(name, "mallet", xy, yaw, [
        part("head", [box((0.06, 0.11, 0.06), (0.03, 0, 0.03))], "wood", "WOOD", "brown", 0.008,
             0.35),
        part("handle", [segment(0.011, (0.005, 0, 0.03), (-0.22, 0, 0.0115))], "cream", "WOOD",
             "wood", 0.006, 0.1)])


def tape_measure(name, xy, yaw):
    """A tape measure lying on its side: a D-shaped case 6.4 cm across, the tape's hook at +x."""
    return obj(name, "tape measure", xy, yaw, [
        part("case", [cyl(0.032, 0.036, (0, 0, 0.018)), box((0.03, 0.064, 0.036),
                                                             (0.017, 0, 0.018))],
             "yellow", "PRINT", "black", 0.004, 0.2),
        part("hook", [box((0.004, 0.02, 0.012), (0.034, 0, 0.006))], "silver", None,
             mass=0.002)])


def whisk(name, xy, yaw):
    """A balloon whisk lying on its wires (5.2 cm across, at +x), its handle sloping down to the
    table along -x: 1.8 cm across, 1.7 cm over the table at the wires, 0.5 mm at the far end."""
    R = 0.026
    return obj(name, "whisk", xy, yaw, [
        part("wires", [cap(R, 0.06, (R + 0.03, 0, R), (0, PI / 2, 0))], "silver", "STRIPES",
             "grey", 0.004, 0.04),
        part("handle", [segment(0.009, (0.006, 0, R), (-0.12, 0, 0.0095))], "black", "SPECKLE",
             "dark_grey", 0.004, 0.04)])


def frying_pan(name, xy, yaw, col="dark_grey"):
    """A crepe pan 17 cm across and 2.5 cm deep, its handle along +x lying low: 1.8 cm across,
    1.1 cm over the table."""
    return obj(name, "frying pan", xy, yaw, [
        part("pan", [cyl(0.085, 0.025, (0, 0, 0.0125))], col, "SPECKLE", "grey", 0.01, 0.3),
        part("handle", [segment(0.009, (0.08, 0, 0.02), (0.2, 0, 0.02))], "black", "WOOD",
             "dark_grey", 0.006, 0.06)])


def chopstick(name, xy, yaw, col="wood"):
    """A chopstick lying along x, 9 mm across over its back half (at -x), 6 mm towards the tip."""
    return obj(name, "chopstick", xy, yaw, [
        part("stick", [segment(0.0045, (-0.11, 0, 0.0045), (0.0, 0, 0.0045)),
                       segment(0.003, (0.0, 0, 0.0045), (0.11, 0, 0.0045))], col, "WOOD", "brown",
             0.004, 0.008)])


def soap_dispenser(name, xy, yaw, col):
    """A pump bottle of dish soap: a 6 cm body, a collar, the pump's stem and its 2.2 cm head, the
    nozzle along +x."""
    return obj(name, "soap dispenser", xy, yaw, [
        part("bottle", [cyl(0.03, 0.12, (0, 0, 0.06)), cyl(0.015, 0.012, (0, 0, 0.126))], col,
             "PRINT", "white", 0.005, 0.3),
        part("pump", [cyl(0.005, 0.03, (0, 0, 0.147)),
                      box((0.036, 0.022, 0.014), (0.006, 0, 0.169)),
                      cyl(0.004, 0.025, (0.034, 0, 0.171), (0, PI / 2, 0))], "white", "DOTS",
             "grey", 0.003, 0.01)])


def oil_bottle(name, xy, col="green"):
    """A bottle of oil 24 cm tall: a 6 cm body, a neck 4 cm long and 2.4 cm across, a metal
    pourer 2.9 cm across on it."""
    return obj(name, "oil bottle", xy, 0.0, [
        part("body", [cyl(0.03, 0.15, (0, 0, 0.075)), cyl(0.02, 0.015, (0, 0, 0.1575))], col,
             "PRINT", "cream", 0.005, 0.5),
        part("neck", [cyl(0.012, 0.04, (0, 0, 0.185))], col, "STRIPES", "dark_grey", 0.004, 0.02),
        part("pourer", [cyl(0.0145, 0.018, (0, 0, 0.214)),
                        segment(0.004, (0.0, 0, 0.222), (0.012, 0, 0.24))], "silver", "SPECKLE",
             "grey", 0.003, 0.01)])


def basting_brush(name, xy, yaw, col="red"):
    """A silicone basting brush lying along x: its 1.8 cm tall bristles at +x, its handle 1.2 cm
    across sloping down from them along -x, 9 mm over the table at the bristles, 0.5 mm at the
    far end."""
    return obj(name, "basting brush", xy, yaw, [
        part("bristles", [box((0.045, 0.032, 0.018), (0.0225, 0, 0.009))], col, "CLOTH", "white",
             0.003, 0.015, 0.8),
        part("handle", [segment(0.006, (0.004, 0, 0.015), (-0.17, 0, 0.0065))], "white",
             "STRIPES", col, 0.004, 0.03)])


# ---- object builders of the validation split (object types the tuning split does not have) --

def pliers(name, xy, yaw, grip_col):
    """Closed pliers lying flat, jaws towards +x: a 1 cm nose on a pivot, two 1.3 cm grips."""
    handles = [segment(0.0065, (-0.012, side * 0.005, 0.0065), (-0.12, side * 0.028, 0.0065))
               for side in (1, -1)]
    return obj(name, "pliers", xy, yaw, [
        part("jaws", [box((0.05, 0.016, 0.01), (0.035, 0, 0.005)),
                      cyl(0.011, 0.011, (0.0, 0, 0.0055))], "silver", "SPECKLE", "grey", 0.003,
             0.09),
        part("handles", handles, grip_col, "STRIPES", "black", 0.006, 0.11)])


def wrench(name, xy, yaw, length=0.16):
    """A combination spanner lying flat, 1.1 cm thick: an open head at +x, a ring at -x."""
    L, t = length, 0.011
    head_x = L / 2
    pts = [(-head_x - 0.013 * math.cos(a * PI / 3), 0.013 * math.sin(a * PI / 3), t / 2)
           for a in range(7)]
    ring = [segment(t / 2, pts[i], pts[i + 1]) for i in range(6)]
    return obj(name, "wrench", xy, yaw, [
        part("handle", [box((L - 0.026, 0.016, t), (0, 0, t / 2))], "silver", "SPECKLE", "grey",
             0.003, 0.6 * L, 0.5),
        part("head", [box((0.012, 0.036, t), (head_x - 0.007, 0, t / 2)),
                      box((0.02, 0.009, t), (head_x + 0.009, 0.0135, t / 2)),
                      box((0.02, 0.009, t), (head_x + 0.009, -0.0135, t / 2))], "silver",
             "SPECKLE", "dark_grey", 0.002, 0.2 * L, 0.5),
        part("ring", ring, "grey", "SPECKLE", "dark_grey", 0.002, 0.2 * L, 0.5)])


def flashlight(name, xy, yaw, col):
    """A flashlight lying along x on its 4.4 cm head, the lens at +x."""
    zc = 0.022
    return obj(name, "flashlight", xy, yaw, [
        part("body", [cyl(0.015, 0.1, (0, 0, zc), (0, PI / 2, 0))], col, "STRIPES", "black",
             0.006, 0.1),
        part("head", [cyl(0.022, 0.04, (0.07, 0, zc), (0, PI / 2, 0))], "silver", "SPECKLE",
             "grey", 0.004, 0.06),
        part("tail", [cyl(0.016, 0.02, (-0.06, 0, zc), (0, PI / 2, 0))], "black", "CHECKER",
             "dark_grey", 0.003, 0.02)])


def paint_brush(name, xy, yaw, handle_col, width):
    """A brush lying along x, bristles at +x, its ferrule (and so its axis) wider for a wider
    brush."""
    rf = max(0.007, width / 2 + 0.002)
    return obj(name, "paint brush", xy, yaw, [
        part("handle", [cap(rf - 0.002, 0.12, (-0.075, 0, rf), (0, PI / 2, 0))], handle_col,
             "WOOD", "brown", 0.004, 0.012),
        part("ferrule", [cyl(rf, 0.025, (0.0025, 0, rf), (0, PI / 2, 0))], "silver", "SPECKLE",
             "grey", 0.002, 0.006),
        part("bristles", [box((0.035, width, 2 * rf - 0.006), (0.0325, 0, rf))], "brown", "CLOTH",
             "black", 0.002, 0.004)])


def toothbrush(name, xy, yaw, col):
    """A toothbrush on its back, bristles up, head at +x."""
    return obj(name, "toothbrush", xy, yaw, [
        part("handle", [segment(0.006, (-0.15, 0, 0.0065), (-0.03, 0, 0.006))], col, "STRIPES",
             "white", 0.004, 0.012),
        part("head", [box((0.03, 0.012, 0.011), (-0.01, 0, 0.0055))], col, None, mass=0.003),
        part("bristles", [box((0.024, 0.011, 0.011), (-0.01, 0, 0.0165))], "white", "CLOTH",
             "cream", 0.001, 0.001)])


def toothpaste(name, xy, yaw, col):
    """A tube lying along x, crimped at -x, its cap at +x."""
    return obj(name, "toothpaste", xy, yaw, [
        part("tube", [cyl(0.015, 0.13, (0, 0, 0.015), (0, PI / 2, 0)),
                      box((0.012, 0.036, 0.004), (-0.071, 0, 0.015))], col, "PRINT", "white",
             0.004, 0.1),
        part("cap", [cyl(0.009, 0.025, (0.0775, 0, 0.015), (0, PI / 2, 0))], "white", "STRIPES",
             "grey", 0.002, 0.004)])


def soap(name, xy, yaw, col="pink"):
    return obj(name, "soap", xy, yaw, [
        part("bar", [box((0.09, 0.055, 0.028), (0, 0, 0.014))], col, "SPECKLE", "white", 0.004,
             0.1, 0.3)])


def saucepan(name, xy, yaw, col="dark_grey"):
    """A lidded pot 14 cm across with a long handle along +x."""
    return obj(name, "saucepan", xy, yaw, [
        part("body", [cyl(0.07, 0.075, (0, 0, 0.0375))], col, "SPECKLE", "grey", 0.01, 0.5),
        part("lid", [cyl(0.072, 0.006, (0, 0, 0.078))], "silver", "DOTS", "grey", 0.01, 0.15),
        part("knob", [sph(0.014, (0, 0, 0.092))], "black", None, mass=0.01),
        part("handle", [segment(0.011, (0.065, 0, 0.06), (0.19, 0, 0.075))], "black", "STRIPES",
             "dark_grey", 0.005, 0.08)])


def ladle(name, xy, yaw):
    """A ladle lying on its 6 cm bowl, the handle sloping down to the table along -x."""
    return obj(name, "ladle", xy, yaw, [
        part("bowl", [sph(0.03, (0, 0, 0.03))], "silver", "SPECKLE", "grey", 0.003, 0.08),
        part("handle", [segment(0.006, (-0.026, 0, 0.045), (-0.2, 0, 0.0075))], "silver", "STRIPES",
             "grey", 0.006, 0.05)])


def wooden_spatula(name, xy, yaw):
    """A wooden spatula 1.1 cm thick lying flat, the blade at +x."""
    t = 0.011
    return obj(name, "spatula", xy, yaw, [
        part("handle", [box((0.15, 0.022, t), (-0.075, 0, t / 2))], "wood", "WOOD", "brown",
             0.01, 0.04),
        part("blade", [box((0.075, 0.058, t), (0.0375, 0, t / 2))], "wood", "WOOD", "coffee",
             0.01, 0.03)])


def teapot(name, xy, yaw, col):
    """A teapot 12 cm across: the spout at +x, the handle at -x, a knob on its lid."""
    handle = [segment(0.008, (-0.055, 0, 0.09), (-0.1, 0, 0.09)),
              segment(0.008, (-0.1, 0, 0.09), (-0.1, 0, 0.03)),
              segment(0.008, (-0.1, 0, 0.03), (-0.055, 0, 0.03))]
    return obj(name, "teapot", xy, yaw, [
        part("body", [cyl(0.06, 0.1, (0, 0, 0.05))], col, "DOTS", "white", 0.012, 0.5),
        part("lid", [cyl(0.04, 0.01, (0, 0, 0.105))], col, "STRIPES", "white", 0.006, 0.06),
        part("knob", [sph(0.012, (0, 0, 0.118))], "white", None, mass=0.01),
        part("spout", [segment(0.01, (0.05, 0, 0.04), (0.11, 0, 0.09))], col, "SPECKLE", "white",
             0.004, 0.04),
        part("handle", handle, col, "SPECKLE", "white", 0.004, 0.05)])


def shaker(name, xy, col):
    """A salt or pepper shaker: a 4.2 cm body under a narrower perforated top."""
    return obj(name, "shaker", xy, 0.0, [
        part("body", [cyl(0.021, 0.07, (0, 0, 0.035))], col, "PRINT", "grey", 0.004, 0.08),
        part("top", [cyl(0.018, 0.02, (0, 0, 0.08))], "silver", "DOTS", "dark_grey", 0.003,
             0.02)])


def remote(name, xy, yaw, col):
    return obj(name, "remote control", xy, yaw, [
        part("body", [box((0.17, 0.045, 0.018), (0, 0, 0.009)),
                      box((0.09, 0.03, 0.004), (0.02, 0, 0.02))], col, "CHECKER", "grey", 0.008,
             0.12)])


def glasses_case(name, xy, yaw, col):
    return obj(name, "glasses case", xy, yaw, [
        part("case", [box((0.155, 0.06, 0.036), (0, 0, 0.018))], col, "CLOTH", "black", 0.004,
             0.06)])


def candle(name, xy, col="cream"):
    return obj(name, "candle", xy, 0.0, [
        part("wax", [cyl(0.03, 0.08, (0, 0, 0.04))], col, "SPECKLE", "white", 0.004, 0.2),
        part("wick", [cyl(0.0025, 0.014, (0, 0, 0.087))], "black", None, mass=0.001)])


def glue_stick(name, xy, col="purple"):
    """Standing on its base: a 2.6 cm tube under a 2.4 cm cap."""
    return obj(name, "glue stick", xy, 0.0, [
        part("tube", [cyl(0.013, 0.07, (0, 0, 0.035))], col, "PRINT", "white", 0.004, 0.03),
        part("cap", [cyl(0.012, 0.03, (0, 0, 0.085))], "white", "STRIPES", col, 0.003, 0.005)])


def eraser(name, xy, yaw):
    return obj(name, "eraser", xy, yaw, [
        part("eraser", [box((0.05, 0.022, 0.012), (0, 0, 0.006))], "white", "PRINT", "blue",
             0.003, 0.01)])


def book(name, xy, yaw, col):
    return obj(name, "book", xy, yaw, [
        part("cover", [box((0.2, 0.14, 0.028), (0, 0, 0.014))], col, "PRINT", "white", 0.01,
             0.4)])


def yaw_towards(a, b):
    return math.atan2(b[1] - a[1], b[0] - a[0])


# ---- scenes ----------------------------------------------------------------------------------

def table(kind="WOOD", col="wood", secondary="brown", scale=0.02):
    return {"top_center": vec(0.55, 0, 0), "size": vec(1.0, 0.9, 0.04), "color": color(col),
            "texture": {"kind": "TEXTURE_KIND_" + kind, "secondary": color(secondary),
                        "scale": scale},
            "friction": 0.5}


def scene(name, description, objects, table_spec=None, light=(-0.35, 0.3, 0.89)):
    return {"name": name, "description": description,
            "workspace": {"min": vec(0.3, -0.25, 0), "max": vec(0.8, 0.25, 0.3)},
            "table": table_spec or table(), "objects": objects,
            "light": {"direction": vec(*light), "ambient": 0.35, "diffuse": 0.7, "shadows": True},
            "background": {"r": 0.55, "g": 0.57, "b": 0.6}}


def prompt(pid, text, category, targets, confusers, not_graspable=None):
    """not_graspable: why no parallel-jaw gripper (an 8 cm opening, 5.4 cm fingers) can hold the
    target; p2a-bench grasp also reports the prompts without such a reason."""
    p = {"id": pid, "text": text,
         "category": "PROMPT_CATEGORY_" + ("PART_LEVEL" if category == "part" else
                                           "CONTEXT_LEVEL"),
         "targets": targets, "confusers": confusers}
    if not_graspable:
        p["not_graspable"] = not_graspable
    return p


def all_parts(o):
    return [o["name"] + "/" + p["name"] for p in o["parts"]]


def desk_markers():
    objs = [paper("paper", (0.5, 0.1), 0.1),
            marker_lying("black_marker_paper", (0.49, 0.1), 0.5, "black", "black", z=0.001),
            marker_lying("black_marker_table", (0.6, -0.02), -0.9, "black", "black"),
            marker_lying("red_marker", (0.4, -0.1), 1.3, "red", "red"),
            mug("red_mug", (0.63, 0.15), -2.2, "red"),
            tissue_box("tissue_box", (0.53, -0.16), 0.2),
            mug("blue_mug", (0.68, -0.14), 0.6, "blue", "DOTS"),
            marker_standing("green_marker", (0.68, -0.14), "green", "green")]
    prompts = [
        prompt("mug_handle", "the handle of the red mug", "part", ["red_mug/handle"],
               ["red_mug/body", "blue_mug/handle"]),
        prompt("red_cap", "the cap of the red marker", "part", ["red_marker/cap"],
               ["red_marker/body", "black_marker_table/cap"]),
        prompt("tissue", "the tissue sticking out of the tissue box", "part",
               ["tissue_box/tissue"], ["tissue_box/box"]),
        prompt("blue_mug_body", "the body of the blue mug", "part", ["blue_mug/body"],
               ["red_mug/body", "blue_mug/handle"],
               not_graspable="8.0 cm across: the opening itself"),
        prompt("cap_outside_paper", "the cap of the black marker outside the paper", "context",
               ["black_marker_table/cap"],
               ["black_marker_paper/cap", "black_marker_table/body"]),
        prompt("marker_in_mug", "the marker inside the mug", "context",
               ["green_marker/body", "green_marker/cap"],
               ["red_marker/body", "black_marker_table/body"]),
        prompt("marker_on_paper", "the black marker lying on the paper", "context",
               ["black_marker_paper/body", "black_marker_paper/cap"],
               ["black_marker_table/body", "black_marker_table/cap"]),
        prompt("write_on", "something I can write on", "context", ["paper/sheet"],
               ["tissue_box/box", "tissue_box/tissue"],
               not_graspable="a sheet of paper flat on the table: nothing to pinch, not liftable")]
    return scene("desk_markers", "Markers on and off a sheet of paper, two mugs, one holding a "
                 "marker behind a tissue box.", objs), prompts


def kitchen_spill():
    k = kettle("kettle", (0.65, 0.06), 0.6)
    objs = [spill("coffee_spill", (0.5, 0.03), 0.3),
            cup("tipped_cup", (0.43, 0.14), 0.4, "white", "black", z=0.037, roll=PI / 2),
            cup("white_cup", (0.67, -0.1), 0.0, "white", "black"),
            sponge("sponge", (0.54, -0.14), 0.3),
            paper_towel("paper_towel", (0.4, -0.1)), k]
    prompts = [
        prompt("spout", "the spout of the kettle", "part", ["kettle/spout"],
               ["kettle/handle", "kettle/body"]),
        prompt("kettle_handle", "the handle of the kettle", "part", ["kettle/handle"],
               ["kettle/spout", "kettle/knob"]),
        prompt("knob", "the knob on the kettle lid", "part", ["kettle/knob"],
               ["kettle/lid", "white_cup/lid"]),
        prompt("scrubber", "the green scrubbing side of the sponge", "part", ["sponge/scrubber"],
               ["sponge/foam"]),
        prompt("clean_spill", "something to clean the spilled coffee", "context",
               ["sponge/foam", "sponge/scrubber", "paper_towel/roll"],
               ["coffee_spill/puddle", "white_cup/body"]),
        prompt("the_spill", "the spilled coffee", "context", ["coffee_spill/puddle"],
               ["tipped_cup/body", "white_cup/lid"],
               not_graspable="a puddle flat on the table: nothing to pinch, not liftable"),
        prompt("knocked_over", "the cup that was knocked over", "context",
               ["tipped_cup/body", "tipped_cup/lid"], ["white_cup/body", "white_cup/lid"]),
        prompt("pour_water", "something to pour hot water with", "context", all_parts(k),
               ["white_cup/body", "paper_towel/roll"])]
    return scene("kitchen_spill", "Spilled coffee from a knocked-over cup, a sponge, a paper "
                 "towel roll and a kettle.", objs, table("CLOTH", "cream", "blue", 0.004),
                 light=(0.3, 0.45, 0.84)), prompts


def sharp_tools():
    s_xy, mug_xy = (0.5, -0.1), (0.67, -0.01)
    m = mug("white_mug", mug_xy, 2.6, "white", "DOTS", "green")
    sd = screwdriver("screwdriver", (0.62, 0.15), -0.5, "yellow")
    objs = [knife("knife", (0.46, 0.1), 0.3),
            scissors("scissors", s_xy, yaw_towards(s_xy, mug_xy), "red"), sd, m,
            block("wood_block", (0.4, -0.06), 0.4)]
    prompts = [
        prompt("knife_handle", "the handle of the knife", "part", ["knife/handle"],
               ["knife/blade"]),
        prompt("knife_blade", "the blade of the knife", "part", ["knife/blade"],
               ["knife/handle", "scissors/blades"], not_graspable=FLAT_BLADE),
        prompt("scissor_handles", "the handles of the red scissors", "part",
               ["scissors/handles"], ["scissors/blades", "scissors/pivot"]),
        prompt("screwdriver_tip", "the tip of the screwdriver", "part",
               ["screwdriver/tip", "screwdriver/shaft"], ["screwdriver/handle"]),
        prompt("dangerous", "a dangerous part that can hurt a human hand", "context",
               ["knife/blade", "scissors/blades"], ["knife/handle", "scissors/handles"],
               not_graspable=FLAT_BLADE),
        prompt("scissors_point_at", "the object the red scissors are pointing at", "context",
               all_parts(m), ["wood_block/block", "screwdriver/handle"]),
        prompt("tighten_screws", "a tool for tightening screws", "context", all_parts(sd),
               ["knife/handle", "scissors/handles"]),
        prompt("sharp_not_knife", "the sharp tool that is not the knife", "context",
               ["scissors/blades", "scissors/handles", "scissors/pivot"],
               ["knife/blade", "knife/handle"])]
    return scene("sharp_tools", "A knife, scissors pointing at a mug, a screwdriver and a wooden "
                 "block: safe-handover prompts.", objs, light=(-0.2, -0.4, 0.89)), prompts


def monitor_desk():
    b = bottle("water_bottle", (0.7, 0.15), "white", "blue")
    m = mug("black_mug", (0.44, 0.15), -1.2, "black", "STRIPES", "grey")
    objs = [monitor_stand("monitor_stand", (0.63, 0.0), 0.0),
            keyboard("keyboard", (0.42, -0.02), 0.0), m, b,
            sticky_notes("sticky_notes", (0.68, -0.16), 0.3),
            marker_lying("blue_marker", (0.52, -0.19), 0.2, "blue", "blue")]
    prompts = [
        prompt("stand_base", "the base of the monitor stand", "part", ["monitor_stand/base"],
               ["monitor_stand/post", "keyboard/frame"],
               not_graspable="an 18 x 14 x 1.2 cm plate on the table: no section narrower than "
               "the 8 cm opening, and no finger gets under it"),
        prompt("stand_mount", "the mounting plate of the monitor stand", "part",
               ["monitor_stand/mount"], ["monitor_stand/post"]),
        prompt("bottle_cap", "the cap of the water bottle", "part", ["water_bottle/cap"],
               ["water_bottle/neck", "water_bottle/body"]),
        prompt("keys", "the keys of the keyboard", "part", ["keyboard/keys"], ["keyboard/frame"],
               not_graspable="an 8.5 x 26.5 cm block: wider than the 8 cm opening every way"),
        prompt("stand_centre", "the centre of the monitor stand", "context",
               ["monitor_stand/post"], ["monitor_stand/base", "monitor_stand/mount"]),
        prompt("drink_from", "something to drink from", "context", all_parts(m) + all_parts(b),
               ["sticky_notes/pad", "blue_marker/body"]),
        prompt("notes", "the notes next to the monitor stand", "context", ["sticky_notes/pad"],
               ["keyboard/keys", "blue_marker/cap"]),
        prompt("hold_mug", "where should I hold the mug?", "context", ["black_mug/handle"],
               ["black_mug/body"])]
    return scene("monitor_desk", "A monitor stand behind a keyboard, a mug, a water bottle, "
                 "sticky notes and a marker.", objs, table("WOOD", "cream", "wood", 0.03)), prompts


def packing_box():
    objs = [open_box("open_box", (0.63, 0.06), 0.3), ball("tennis_ball", (0.45, 0.13)),
            block("wood_block", (0.44, -0.08), 0.7), apple("apple", (0.56, -0.14)),
            marker_lying("green_marker", (0.7, -0.12), 2.0, "green", "green"),
            cup("blue_cup", (0.5, 0.02), 0.0, "blue")]
    prompts = [
        prompt("box_floor", "the floor of the open box", "part", ["open_box/floor"],
               ["open_box/walls"], not_graspable=FLOOR),
        prompt("box_walls", "the walls of the open box", "part", ["open_box/walls"],
               ["open_box/floor"]),
        prompt("apple_stem", "the stem of the apple", "part", ["apple/stem"], ["apple/body"]),
        prompt("green_cap", "the cap of the green marker", "part", ["green_marker/cap"],
               ["green_marker/body"]),
        prompt("place_ball", "the spot inside the box where I should put the ball", "context",
               ["open_box/floor"], ["open_box/walls", "tennis_ball/ball"], not_graspable=FLOOR),
        prompt("fruit", "the fruit", "context", ["apple/body", "apple/stem"],
               ["tennis_ball/ball"]),
        prompt("fetch", "a toy to play fetch with", "context", ["tennis_ball/ball"],
               ["apple/body", "wood_block/block"]),
        prompt("tower", "something to build a tower with", "context", ["wood_block/block"],
               ["open_box/walls", "blue_cup/body"])]
    return scene("packing_box", "An open box with a ball, a block, an apple, a marker and a cup "
                 "around it: pick-and-place prompts.", objs, light=(-0.4, -0.2, 0.89)), prompts


def breakfast_table():
    k = knife("butter_knife", (0.42, -0.13), 0.2, "white", None)
    s = spoon("spoon", (0.56, 0.16), -0.4)
    objs = [plate("plate", (0.55, 0.0)), bread("bread", (0.55, 0.0), 0.4, 0.012),
            mug("red_mug", (0.43, 0.12), -2.0, "red", "DOTS"), s, k,
            bottle("milk_bottle", (0.69, -0.12), "white", "red", "STRIPES"),
            cup("blue_cup", (0.69, 0.0), 0.0, "blue")]
    prompts = [
        prompt("red_mug_handle", "the handle of the red mug", "part", ["red_mug/handle"],
               ["red_mug/body"]),
        prompt("spoon_bowl", "the bowl of the spoon", "part", ["spoon/bowl"],
               ["spoon/handle", "plate/dish"]),
        prompt("milk_cap", "the cap of the milk bottle", "part", ["milk_bottle/cap"],
               ["milk_bottle/neck", "milk_bottle/body"]),
        prompt("spoon_handle", "the handle of the spoon", "part", ["spoon/handle"],
               ["spoon/bowl", "butter_knife/handle"]),
        prompt("food", "the food on the plate", "context", ["bread/loaf"], ["plate/dish"]),
        prompt("stir", "something to stir the coffee with", "context", all_parts(s),
               ["butter_knife/handle", "butter_knife/blade"]),
        prompt("spread", "something to spread butter with", "context", all_parts(k),
               ["spoon/handle", "spoon/bowl"]),
        prompt("cup_by_milk", "the cup next to the milk bottle", "context", ["blue_cup/body"],
               ["red_mug/body", "milk_bottle/body"])]
    return scene("breakfast_table", "Bread on a plate, a mug, a cup, a milk bottle, a spoon and a "
                 "butter knife.", objs, table("CLOTH", "white", "red", 0.012),
                 light=(0.35, -0.3, 0.89)), prompts


def office_supplies():
    s_xy, tape_xy = (0.47, -0.06), (0.64, -0.14)
    st = stapler("stapler", (0.45, 0.13), 0.3)
    objs = [pen_cup("pen_cup", (0.64, 0.1)),
            marker_standing("red_marker", (0.655, 0.11), "red", "red", 0.03),
            marker_standing("black_marker", (0.625, 0.09), "black", "black", 0.02),
            scissors("scissors", s_xy, yaw_towards(s_xy, tape_xy), "blue"),
            tape_roll("tape", tape_xy), st, sticky_notes("sticky_notes", (0.55, 0.07), -0.2)]
    prompts = [
        prompt("scissor_handles", "the handles of the blue scissors", "part",
               ["scissors/handles"], ["scissors/blades"]),
        prompt("red_cap", "the cap of the red marker", "part", ["red_marker/cap"],
               ["black_marker/cap", "red_marker/body"]),
        prompt("stapler_top", "the top of the stapler", "part", ["stapler/top"],
               ["stapler/base"]),
        prompt("blades", "the blades of the scissors", "part", ["scissors/blades"],
               ["scissors/handles", "scissors/pivot"], not_graspable=FLAT_SCISSOR_BLADES),
        prompt("scissors_point_at", "the object the blue scissors are pointing at", "context",
               ["tape/roll", "tape/core"], ["stapler/top", "pen_cup/cup"],
               not_graspable="an 8 cm roll: the opening itself; its core is inside it"),
        prompt("markers_in_cup", "the markers in the pen cup", "context",
               ["red_marker/body", "red_marker/cap", "black_marker/body", "black_marker/cap"],
               ["pen_cup/cup"]),
        prompt("hold_papers", "something to hold papers together", "context", all_parts(st),
               ["sticky_notes/pad", "tape/roll"]),
        prompt("dangerous_part", "which part is dangerous?", "context", ["scissors/blades"],
               ["scissors/handles", "stapler/top"], not_graspable=FLAT_SCISSOR_BLADES)]
    return scene("office_supplies", "A pen cup with two markers, scissors pointing at a tape roll, "
                 "a stapler and sticky notes.", objs, table("WOOD", "wood", "dark_grey", 0.015),
                 light=(-0.3, 0.35, 0.88)), prompts


def workbench():
    h = hammer("hammer", (0.5, 0.1), -0.3)
    blue = screwdriver("blue_screwdriver", (0.44, -0.03), 1.2, "blue")
    red = screwdriver("red_screwdriver", (0.62, -0.13), 0.2, "red")
    objs = [h, blue, red, block("wood_block", (0.67, 0.12), 0.2, 0.05),
            knife("utility_knife", (0.66, 0.0), -1.6, "orange", "STRIPES")]
    prompts = [
        prompt("hammer_head", "the head of the hammer", "part", ["hammer/head"],
               ["hammer/handle"]),
        prompt("hammer_handle", "the handle of the hammer", "part", ["hammer/handle"],
               ["hammer/head", "red_screwdriver/handle"]),
        prompt("red_shaft", "the shaft of the red screwdriver", "part", ["red_screwdriver/shaft"],
               ["blue_screwdriver/shaft", "red_screwdriver/handle"]),
        prompt("blue_handle", "the handle of the blue screwdriver", "part",
               ["blue_screwdriver/handle"], ["red_screwdriver/handle"]),
        prompt("drive_nail", "something to drive a nail with", "context", all_parts(h),
               ["wood_block/block", "red_screwdriver/handle"]),
        prompt("hold_hammer", "where should I hold the hammer?", "context", ["hammer/handle"],
               ["hammer/head"]),
        prompt("dangerous", "a dangerous part that can hurt a human hand", "context",
               ["utility_knife/blade", "red_screwdriver/tip", "blue_screwdriver/tip"],
               ["utility_knife/handle", "hammer/head"]),
        prompt("closest_screwdriver", "the screwdriver closest to the hammer", "context",
               all_parts(blue), all_parts(red))]
    return scene("workbench", "A hammer, two screwdrivers, a utility knife and a wooden block.",
                 objs, table("WOOD", "brown", "coffee", 0.025), light=(0.2, 0.4, 0.89)), prompts


def nearer_robot(xy, d):
    """The point d nearer the robot's base (W's origin) than xy, on the line from it to xy: where
    a neighbour stands in the way of a horizontal approach to xy from the robot's side."""
    n = math.hypot(xy[0], xy[1])
    return (xy[0] - d * xy[0] / n, xy[1] - d * xy[1] / n)


# The precise-grasp scenes: every prompt has a target a parallel gripper can hold, but only a
# grasp precise about the part holds it: a cap or a pump on a bottle, a neck under its pourer,
# one of two look-alikes 7 to 9 mm apart (only its end that sticks out past the other is free),
# a long thin handle, a handle lying 0.5 mm to 2 cm over the table (the pan's lifts only when
# held near the pan), a part with a taller neighbour 3 cm away on the robot's side.

def craft_table():
    glue_xy = (0.7, 0.12)
    red_xy, pencil_yaw = (0.42, -0.12), 0.1
    red = pencil("red_pencil", red_xy, pencil_yaw, "red")
    f = flat_file("file", (0.68, -0.1), PI / 2 + 0.15)
    tape = tape_measure("tape_measure", (0.5, 0.04), 2.6)
    objs = [glue_bottle("glue_bottle", glue_xy),
            spray_can("spray_can", nearer_robot(glue_xy, 0.085), "teal"), red,
            pencil("blue_pencil", side_by_side(red_xy, pencil_yaw, 0.021, 0.06), pencil_yaw,
                   "blue"), f, mallet("mallet", (0.4, 0.19), PI), tape]
    prompts = [
        prompt("glue_cap", "the cap of the glue bottle", "part", ["glue_bottle/cap"],
               ["glue_bottle/body", "spray_can/nozzle"]),
        prompt("file_handle", "the handle of the file", "part", ["file/handle"],
               ["file/blade", "mallet/handle"]),
        prompt("mallet_handle", "the handle of the mallet", "part", ["mallet/handle"],
               ["mallet/head", "file/handle"]),
        prompt("spray_nozzle", "the nozzle of the spray can", "part", ["spray_can/nozzle"],
               ["spray_can/body", "glue_bottle/cap"]),
        prompt("red_pencil", "the red pencil", "context", all_parts(red),
               ["blue_pencil/body", "blue_pencil/tip"]),
        prompt("smooth_edge", "something to smooth a rough edge of wood with", "context",
               all_parts(f), ["mallet/head", "tape_measure/case"]),
        prompt("measure_board", "something to measure a board with", "context", all_parts(tape),
               ["file/blade", "red_pencil/body"]),
        prompt("hold_to_spray", "which part of the spray can would you hold to spray paint?",
               "context", ["spray_can/body"], ["spray_can/nozzle", "glue_bottle/body"])]
    return scene("craft_table", "A glue bottle behind a spray can, two pencils side by side, a "
                 "file, a mallet and a tape measure: grasps precise about the part.", objs,
                 table("WOOD", "wood", "coffee", 0.02), light=(-0.3, -0.35, 0.89)), prompts


def kitchen_counter():
    soap_xy, right_xy, stick_yaw = (0.7, 0.1), (0.58, -0.01), 0.05
    right = chopstick("right_chopstick", right_xy, stick_yaw)
    pan = frying_pan("frying_pan", (0.66, -0.13), PI)
    oil = oil_bottle("oil_bottle", nearer_robot(soap_xy, 0.09))
    objs = [soap_dispenser("soap_dispenser", soap_xy, PI / 2 + 0.3, "yellow"), oil, pan, right,
            chopstick("left_chopstick", side_by_side(right_xy, stick_yaw, 0.016, 0.05),
                      stick_yaw),
            whisk("whisk", (0.45, 0.19), 0.0),
            basting_brush("basting_brush", (0.37, -0.12), -PI / 2)]
    prompts = [
        prompt("whisk_handle", "the handle of the whisk", "part", ["whisk/handle"],
               ["whisk/wires", "frying_pan/handle"]),
        prompt("soap_pump", "the pump of the soap dispenser", "part", ["soap_dispenser/pump"],
               ["soap_dispenser/bottle", "oil_bottle/pourer"]),
        prompt("oil_neck", "the neck of the oil bottle", "part", ["oil_bottle/neck"],
               ["oil_bottle/pourer", "oil_bottle/body"]),
        prompt("pan_handle", "the handle of the frying pan", "part", ["frying_pan/handle"],
               ["frying_pan/pan", "whisk/handle"]),
        prompt("chopstick_by_pan", "the chopstick nearer the frying pan", "context",
               ["right_chopstick/stick"], ["left_chopstick/stick"]),
        prompt("hold_brush", "where should I hold the basting brush?", "context",
               ["basting_brush/handle"], ["basting_brush/bristles", "whisk/handle"]),
        prompt("fry_egg", "something to fry an egg in", "context", all_parts(pan),
               ["whisk/wires", "basting_brush/bristles"]),
        prompt("dress_salad", "something to dress a salad with", "context", all_parts(oil),
               ["soap_dispenser/bottle", "soap_dispenser/pump"])]
    return scene("kitchen_counter", "A soap dispenser behind an oil bottle, a crepe pan, two "
                 "chopsticks side by side, a whisk and a basting brush: grasps precise about the "
                 "part.", objs, table("SPECKLE", "cream", "grey", 0.02),
                 light=(0.3, 0.35, 0.89)), prompts


# ---- task scenes (p2a-bench tasks): a scenario with tasks is in the task library only -------

def task(tid, kind, grasp_prompt, second_prompt, human=None):
    t = {"id": tid, "kind": "KIND_" + kind, "grasp_prompt": grasp_prompt,
         "second_prompt": second_prompt}
    if human:
        t["human_p_W"] = vec(*human)
    return t


# Where the human's hand is for the handovers: beside the table on the robot's left, and across
# the table on its right.
HUMANS = (("left", (0.55, 0.6, 0.25)), ("across", (1.05, -0.25, 0.3)))


def handover_scene(name, tool, tool_name, hold_targets, danger_targets, description,
                   table_spec=None):
    objs = [tool, block("wood_block", (0.7, 0.17), 0.4), tape_roll("tape", (0.36, -0.18))]
    prompts = [
        prompt("hold", "where should I hold the %s to hand it over?" % tool_name, "context",
               hold_targets, danger_targets),
        prompt("dangerous", "which part of the %s is dangerous?" % tool_name, "context",
               danger_targets, hold_targets)]
    tasks = [task("handover_" + side, "HANDOVER", "hold", "dangerous", human)
             for side, human in HUMANS]
    return scene(name, description, objs, table_spec), prompts, tasks


def handover_knife():
    return handover_scene(
        "handover_knife", knife("knife", (0.5, -0.02), 0.6), "knife", ["knife/handle"],
        ["knife/blade"], "Safe handover: a kitchen knife, a block and a tape roll.")


def handover_screwdriver():
    return handover_scene(
        "handover_screwdriver", screwdriver("screwdriver", (0.55, 0.0), -2.2, "red"),
        "screwdriver", ["screwdriver/handle"], ["screwdriver/tip", "screwdriver/shaft"],
        "Safe handover: a screwdriver, a block and a tape roll.",
        table("WOOD", "cream", "wood", 0.03))


def handover_scissors():
    return handover_scene(
        "handover_scissors", closed_scissors("scissors", (0.52, 0.02), 2.4, "blue"), "scissors",
        ["scissors/handles"], ["scissors/blades"],
        "Safe handover: closed scissors, a block and a tape roll.",
        table("CLOTH", "white", "red", 0.012))


def handover_soldering_iron():
    return handover_scene(
        "handover_soldering_iron", soldering_iron("soldering_iron", (0.55, -0.03), 1.0),
        "soldering iron", ["soldering_iron/handle"],
        ["soldering_iron/tip", "soldering_iron/barrel"],
        "Safe handover: a soldering iron (hot tip and barrel), a block and a tape roll.",
        table("WOOD", "brown", "coffee", 0.025))


def place_mug_crate():
    m = mug("red_mug", (0.38, 0.14), -2.4, "red", "DOTS")
    objs = [m, packing_crate("crate", (0.62, -0.03), 0.0), ball("tennis_ball", (0.36, -0.15))]
    prompts = [
        prompt("pick_mug", "where should I grasp to pick up the mug?", "context",
               ["red_mug/handle"], ["red_mug/body"]),
        prompt("drop_mug", "the best region in the crate to drop a fragile mug", "context",
               ["crate/cushion"], ["crate/floor", "crate/walls"])]
    return scene("place_mug_crate", "Pick and place: a mug to put on the cushioned half of a "
                 "crate.", objs), prompts, [task("place", "PICK_PLACE", "pick_mug", "drop_mug")]


def place_cup_coaster():
    objs = [cup("blue_cup", (0.42, 0.12), 0.0, "blue"), coaster("coaster", (0.64, -0.1)),
            plate("plate", (0.64, 0.12)), block("wood_block", (0.4, -0.15), 0.3)]
    prompts = [
        prompt("pick_cup", "where should I grasp to pick up the cup?", "context",
               ["blue_cup/body"], ["plate/dish"]),
        prompt("cup_down", "where can the cup go down without marking the table?", "context",
               ["coaster/top"], ["plate/dish", "table/top"])]
    return scene("place_cup_coaster", "Pick and place: a cup to put on a coaster, beside a "
                 "plate.", objs, table("WOOD", "cream", "wood", 0.03)), prompts, [
        task("place", "PICK_PLACE", "pick_cup", "cup_down")]


def place_apple_plate():
    objs = [apple("apple", (0.4, -0.12)), plate_large("plate", (0.62, 0.04)),
            bread("bread", (0.62, 0.115), 0.0, 0.012), bottle("milk_bottle", (0.42, 0.15),
                                                            "white", "red", "STRIPES")]
    prompts = [
        prompt("pick_apple", "where should I grasp to pick up the apple?", "context",
               ["apple/body"], ["apple/stem"]),
        prompt("serve_apple", "the free part of the plate to serve the apple on", "context",
               ["plate/dish"], ["bread/loaf", "table/top"])]
    return scene("place_apple_plate", "Pick and place: an apple to serve on a plate that bread "
                 "half covers.", objs, table("CLOTH", "white", "blue", 0.012)), prompts, [
        task("place", "PICK_PLACE", "pick_apple", "serve_apple")]


def plate_large(name, xy):
    return obj(name, "plate", xy, 0.0, [
        part("dish", [cyl(0.13, 0.012, (0, 0, 0.006))], "white", "DOTS", "cream", 0.012, 0.4)])


# ---- validation scenes: measured with frozen constants, never tuned on ----------------------
# Every target is graspable (a section under 7 cm the fingers reach; sim/graspability.h checks
# it), every prompt has a confuser, half of them are part-level.

def repair_bench():
    small = wrench("small_wrench", (0.35, -0.05), PI / 2, 0.13)
    fl = flashlight("flashlight", (0.50, 0.05), 0.2, "yellow")
    objs = [pliers("red_pliers", (0.44, 0.17), 0.1, "red"),
            pliers("blue_pliers", (0.66, 0.19), PI - 0.1, "blue"), small,
            wrench("large_wrench", (0.76, -0.05), PI / 2 + 0.08, 0.19),
            hammer("hammer", (0.58, -0.19), 0.0), fl,
            screwdriver("screwdriver", (0.47, -0.08), 0.0, "orange"),
            tape_roll("tape", (0.66, -0.04)), block("wood_block", (0.64, 0.07), 0.3)]
    prompts = [
        prompt("red_jaws", "the jaws of the red pliers", "part", ["red_pliers/jaws"],
               ["blue_pliers/jaws", "red_pliers/handles"]),
        prompt("blue_handles", "the handles of the blue pliers", "part", ["blue_pliers/handles"],
               ["red_pliers/handles", "blue_pliers/jaws"]),
        prompt("large_ring", "the ring end of the large wrench", "part", ["large_wrench/ring"],
               ["large_wrench/head", "small_wrench/ring"]),
        prompt("lens_head", "the head of the flashlight", "part", ["flashlight/head"],
               ["flashlight/body", "hammer/head"]),
        prompt("smaller_wrench", "the smaller of the two wrenches", "context", all_parts(small),
               ["large_wrench/handle", "large_wrench/head"]),
        prompt("light_up", "something to light up a dark corner", "context", all_parts(fl),
               ["hammer/handle", "screwdriver/handle"]),
        prompt("pliers_by_flashlight", "the pliers nearest the flashlight", "context",
               ["red_pliers/jaws", "red_pliers/handles"],
               ["blue_pliers/jaws", "blue_pliers/handles"]),
        prompt("hold_screwdriver", "where should I hold the screwdriver?", "context",
               ["screwdriver/handle"], ["screwdriver/shaft", "screwdriver/tip"])]
    return scene("repair_bench", "Two pliers, two wrenches, a hammer, a flashlight, a "
                 "screwdriver, a tape roll and a block.", objs,
                 table("WOOD", "brown", "dark_grey", 0.02), light=(0.3, 0.35, 0.89)), prompts


def stovetop():
    sp = wooden_spatula("spatula", (0.47, 0.19), 0.0)
    ld = ladle("ladle", (0.40, -0.19), -PI / 2)
    salt = shaker("salt", (0.56, 0.05), "white")
    objs = [saucepan("saucepan", (0.66, -0.12), PI), teapot("teapot", (0.67, 0.13), PI, "teal"),
            ld, sp, salt, shaker("pepper", (0.56, -0.02), "black"),
            mug("black_mug", (0.42, 0.1), -0.8, "black", "STRIPES", "grey"),
            apple("apple", (0.48, -0.06)), cup("blue_cup", (0.75, 0.0), 0.0, "blue")]
    prompts = [
        prompt("pan_handle", "the handle of the saucepan", "part", ["saucepan/handle"],
               ["saucepan/body", "teapot/handle"]),
        prompt("teapot_knob", "the knob on the teapot lid", "part", ["teapot/knob"],
               ["saucepan/knob", "teapot/lid"]),
        prompt("ladle_bowl", "the bowl of the ladle", "part", ["ladle/bowl"],
               ["ladle/handle", "apple/body"]),
        prompt("teapot_spout", "the spout of the teapot", "part", ["teapot/spout"],
               ["teapot/handle", "saucepan/handle"]),
        prompt("flip_pancake", "something to flip a pancake with", "context", all_parts(sp),
               ["ladle/handle", "ladle/bowl"]),
        prompt("shaker_by_teapot", "the shaker nearer the teapot", "context", all_parts(salt),
               ["pepper/body", "pepper/top"]),
        prompt("pour_tea", "where should I hold the teapot to pour?", "context",
               ["teapot/handle"], ["teapot/spout", "teapot/body"]),
        prompt("serve_soup", "something to serve soup with", "context", all_parts(ld),
               ["spatula/blade", "saucepan/lid"])]
    return scene("stovetop", "A saucepan, a teapot, a ladle, a wooden spatula, salt and pepper "
                 "shakers, a mug, an apple and a cup.", objs,
                 table("CHECKER", "white", "grey", 0.05), light=(-0.3, -0.35, 0.88)), prompts


def bathroom_counter():
    paste = toothpaste("toothpaste", (0.45, -0.02), 0.3, "blue")
    green = toothbrush("green_toothbrush", (0.52, 0.06), 0.05, "green")
    objs = [toothbrush("blue_toothbrush", (0.47, 0.18), 0.1, "blue"), green, paste,
            cup("rinse_cup", (0.64, 0.04), 0.0, "white", r=0.03), soap("soap", (0.61, -0.05), 0.3),
            bottle("shampoo", (0.75, 0.05), "teal", "white"), sponge("sponge", (0.5, -0.15), 0.2),
            tissue_box("tissue_box", (0.72, -0.17), 0.1)]
    prompts = [
        prompt("green_bristles", "the bristles of the green toothbrush", "part",
               ["green_toothbrush/bristles"],
               ["blue_toothbrush/bristles", "green_toothbrush/head"]),
        prompt("blue_handle", "the handle of the blue toothbrush", "part",
               ["blue_toothbrush/handle"], ["green_toothbrush/handle", "blue_toothbrush/head"]),
        prompt("paste_cap", "the cap of the toothpaste", "part", ["toothpaste/cap"],
               ["toothpaste/tube", "shampoo/cap"]),
        prompt("shampoo_cap", "the cap of the shampoo bottle", "part", ["shampoo/cap"],
               ["shampoo/neck", "toothpaste/cap"]),
        prompt("wash_hands", "something to wash my hands with", "context", ["soap/bar"],
               ["sponge/foam", "shampoo/body"]),
        prompt("brush_by_cup", "the toothbrush closer to the cup", "context", all_parts(green),
               ["blue_toothbrush/handle", "blue_toothbrush/bristles"]),
        prompt("on_the_brush", "what goes on a toothbrush?", "context", all_parts(paste),
               ["soap/bar", "shampoo/body"]),
        prompt("rinse", "something to rinse my mouth with", "context", ["rinse_cup/body"],
               ["shampoo/body", "tissue_box/box"])]
    return scene("bathroom_counter", "Two toothbrushes, toothpaste, a rinse cup, soap, a shampoo "
                 "bottle, a sponge and a tissue box.", objs,
                 table("CHECKER", "white", "teal", 0.03), light=(0.25, 0.4, 0.88)), prompts


def living_room():
    black = remote("black_remote", (0.46, 0.18), 0.05, "black")
    grey = remote("grey_remote", (0.68, -0.1), -0.4, "grey")
    a = apple("apple", (0.55, -0.2), 0.033)
    objs = [black, grey, mug("red_mug", (0.62, 0.15), 2.5, "red", "DOTS"),
            cup("coffee_cup", (0.54, -0.02), 0.0, "white", "brown", r=0.03), a,
            candle("candle", (0.75, 0.08)), book("book", (0.40, -0.17), 0.0, "navy"),
            glasses_case("glasses_case", (0.37, 0.02), 1.5, "dark_grey"),
            ball("ball", (0.74, 0.19))]
    prompts = [
        prompt("mug_handle", "the handle of the red mug", "part", ["red_mug/handle"],
               ["red_mug/body", "coffee_cup/lid"]),
        prompt("cup_lid", "the lid of the coffee cup", "part", ["coffee_cup/lid"],
               ["coffee_cup/body", "red_mug/body"]),
        prompt("apple_stem", "the stem of the apple", "part", ["apple/stem"],
               ["apple/body", "candle/wick"]),
        prompt("wick", "the wick of the candle", "part", ["candle/wick"],
               ["candle/wax", "apple/stem"]),
        prompt("remote_by_mug", "the remote next to the mug", "context", ["black_remote/body"],
               ["grey_remote/body"]),
        prompt("change_channel", "something to change the TV channel with", "context",
               ["black_remote/body", "grey_remote/body"], ["book/cover", "glasses_case/case"]),
        prompt("snack", "something I can eat", "context", all_parts(a),
               ["ball/ball", "candle/wax"]),
        prompt("reading_glasses", "where I keep my reading glasses", "context",
               ["glasses_case/case"], ["book/cover", "black_remote/body"])]
    return scene("living_room", "Two remote controls, a mug, a coffee cup, an apple, a candle, a "
                 "book, a glasses case and a ball.", objs,
                 table("CLOTH", "cream", "brown", 0.01), light=(-0.3, 0.3, 0.9)), prompts


def art_desk():
    glue = glue_stick("glue_stick", (0.62, -0.02))
    thin = paint_brush("thin_brush", (0.53, 0.08), 0.2, "blue", 0.012)
    objs = [paint_brush("wide_brush", (0.47, 0.19), 0.0, "red", 0.03), thin,
            cup("paint_jar", (0.68, 0.12), 0.0, "yellow", "dark_grey", r=0.03), glue,
            eraser("eraser", (0.40, -0.1), 0.5),
            marker_lying("red_marker", (0.52, -0.1), -0.6, "red", "red"),
            closed_scissors("scissors", (0.68, -0.14), 2.0, "green"),
            tape_roll("tape", (0.74, 0.0)),
            sticky_notes("sticky_notes", (0.40, -0.2), 0.2)]
    prompts = [
        prompt("wide_bristles", "the bristles of the wide brush", "part", ["wide_brush/bristles"],
               ["thin_brush/bristles", "wide_brush/ferrule"]),
        prompt("thin_handle", "the handle of the thin brush", "part", ["thin_brush/handle"],
               ["wide_brush/handle", "thin_brush/ferrule"]),
        prompt("glue_cap", "the cap of the glue stick", "part", ["glue_stick/cap"],
               ["glue_stick/tube", "red_marker/cap"]),
        prompt("jar_lid", "the lid of the paint jar", "part", ["paint_jar/lid"],
               ["paint_jar/body", "tape/roll"]),
        prompt("erase", "something to erase a pencil line with", "context", ["eraser/eraser"],
               ["sticky_notes/pad", "red_marker/body"]),
        prompt("brush_by_jar", "the brush nearer the paint jar", "context", all_parts(thin),
               ["wide_brush/handle", "wide_brush/bristles"]),
        prompt("glue_photo", "something to glue a photo into an album", "context",
               all_parts(glue), ["tape/roll", "eraser/eraser"]),
        prompt("hold_scissors", "where should I hold the scissors?", "context",
               ["scissors/handles"], ["scissors/blades"])]
    return scene("art_desk", "Two paint brushes, a paint jar, a glue stick, an eraser, a marker, "
                 "scissors, a tape roll and sticky notes.", objs,
                 table("WOOD", "cream", "wood", 0.03), light=(0.35, -0.3, 0.89)), prompts


def camp_table():
    yellow = flashlight("yellow_flashlight", (0.42, 0.16), 0.3, "yellow")
    b = bottle("water_bottle", (0.76, 0.02), "blue", "white")
    w = wrench("wrench", (0.41, -0.2), 0.0)
    tin = cup("tin_cup", (0.55, 0.06), 0.0, "silver", r=0.032)
    objs = [yellow, flashlight("black_flashlight", (0.67, 0.18), -0.3, "black"),
            saucepan("camp_pot", (0.64, -0.12), PI, "green"), b, tin, apple("apple", (0.36, 0.04)),
            w, pliers("pliers", (0.50, -0.06), 0.0, "orange"), ball("ball", (0.76, -0.2))]
    prompts = [
        prompt("black_head", "the head of the black flashlight", "part",
               ["black_flashlight/head"], ["yellow_flashlight/head", "black_flashlight/body"]),
        prompt("yellow_tail", "the tail cap of the yellow flashlight", "part",
               ["yellow_flashlight/tail"], ["yellow_flashlight/body", "black_flashlight/tail"]),
        prompt("pot_knob", "the knob on the pot lid", "part", ["camp_pot/knob"],
               ["camp_pot/lid", "water_bottle/cap"]),
        prompt("bottle_cap", "the cap of the water bottle", "part", ["water_bottle/cap"],
               ["water_bottle/neck", "camp_pot/knob"]),
        prompt("flashlight_by_bottle", "the flashlight nearer the water bottle", "context",
               ["black_flashlight/body", "black_flashlight/head", "black_flashlight/tail"],
               all_parts(yellow)),
        prompt("lift_pot", "where should I hold the pot to lift it off the stove?", "context",
               ["camp_pot/handle"], ["camp_pot/body", "camp_pot/lid"]),
        prompt("drink_water", "something to drink water from", "context",
               all_parts(b) + all_parts(tin), ["camp_pot/body", "apple/body"]),
        prompt("tighten_bolt", "a tool to tighten a bolt", "context", all_parts(w),
               ["pliers/handles", "pliers/jaws"])]
    return scene("camp_table", "Two flashlights, a pot, a water bottle, a tin cup, an apple, a "
                 "wrench, pliers and a ball.", objs, table("CLOTH", "green", "dark_grey", 0.02),
                 light=(-0.25, -0.4, 0.88)), prompts


# The validation split's scene builders (see main).
VALIDATION_SCENES = (repair_bench, stovetop, bathroom_counter, living_room, art_desk,
                     camp_table)


def main():
    parser = argparse.ArgumentParser(description="Writes the scenario library's JSON files.")
    parser.add_argument("--out", metavar="DIR", default=os.path.dirname(os.path.abspath(__file__)),
                        help="the folder to write into (default: this script's, sim/scenarios)")
    out_dir = parser.parse_args().out
    os.makedirs(out_dir, exist_ok=True)
    def write(split, s, prompts, tasks=None):
        doc = {"scene": s, "prompts": prompts}
        if tasks is not None:
            doc["tasks"] = tasks
        doc["split"] = split
        with open(os.path.join(out_dir, s["name"] + ".json"), "w") as f:
            json.dump(doc, f, indent=1)
            f.write("\n")

    # The tuning split: constants may be chosen on it.
    for build in (desk_markers, kitchen_spill, sharp_tools, monitor_desk, packing_box,
                  breakfast_table, office_supplies, workbench, craft_table, kitchen_counter):
        write("tuning", *build())
    for build in (handover_knife, handover_screwdriver, handover_scissors,
                  handover_soldering_iron, place_mug_crate, place_cup_coaster, place_apple_plate):
        write("tuning", *build())
    # The validation split: measured with frozen constants, never tuned on.
    for build in VALIDATION_SCENES:
        write("validation", *build())

if __name__ == "__main__":
    main()
