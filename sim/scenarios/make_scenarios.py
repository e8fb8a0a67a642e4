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
    "cream": (0.93, 0.87, 0.7),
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


def cup(name, xy, yaw, col, lid_col=None, z=0.0, roll=0.0):
    parts = [part("body", [cyl(0.035, 0.09, (0, 0, 0.045))], col, "PRINT", "white", 0.005, 0.05)]
    if lid_col:
        parts.append(part("lid", [cyl(0.037, 0.008, (0, 0, 0.094))], lid_col, "DOTS", "grey",
                          0.006, 0.005))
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


def apple(name, xy):
    return obj(name, "apple", xy, 0.0, [
        part("body", [sph(0.036, (0, 0, 0.036))], "red", "SPECKLE", "orange", 0.01, 0.15),
        part("stem", [cyl(0.003, 0.018, (0, 0, 0.078), (0.2, 0, 0))], "brown", None, mass=0.001)])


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
               ["knife/handle", "scissors/blades"]),
        prompt("scissor_handles", "the handles of the red scissors", "part",
               ["scissors/handles"], ["scissors/blades", "scissors/pivot"]),
        prompt("screwdriver_tip", "the tip of the screwdriver", "part",
               ["screwdriver/tip", "screwdriver/shaft"], ["screwdriver/handle"]),
        prompt("dangerous", "a dangerous part that can hurt a human hand", "context",
               ["knife/blade", "scissors/blades"], ["knife/handle", "scissors/handles"]),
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
               ["scissors/handles", "scissors/pivot"]),
        prompt("scissors_point_at", "the object the blue scissors are pointing at", "context",
               ["tape/roll", "tape/core"], ["stapler/top", "pen_cup/cup"],
               not_graspable="an 8 cm roll: the opening itself; its core is inside it"),
        prompt("markers_in_cup", "the markers in the pen cup", "context",
               ["red_marker/body", "red_marker/cap", "black_marker/body", "black_marker/cap"],
               ["pen_cup/cup"]),
        prompt("hold_papers", "something to hold papers together", "context", all_parts(st),
               ["sticky_notes/pad", "tape/roll"]),
        prompt("dangerous_part", "which part is dangerous?", "context", ["scissors/blades"],
               ["scissors/handles", "stapler/top"])]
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


def main():
    parser = argparse.ArgumentParser(description="Writes the scenario library's JSON files.")
    parser.add_argument("--out", metavar="DIR", default=os.path.dirname(os.path.abspath(__file__)),
                        help="the folder to write into (default: this script's, sim/scenarios)")
    out_dir = parser.parse_args().out
    os.makedirs(out_dir, exist_ok=True)
    for build in (desk_markers, kitchen_spill, sharp_tools, monitor_desk, packing_box,
                  breakfast_table, office_supplies, workbench):
        s, prompts = build()
        with open(os.path.join(out_dir, s["name"] + ".json"), "w") as f:
            json.dump({"scene": s, "prompts": prompts}, f, indent=1)
            f.write("\n")
    for build in (handover_knife, handover_screwdriver, handover_scissors,
                  handover_soldering_iron, place_mug_crate, place_cup_coaster, place_apple_plate):
        s, prompts, tasks = build()
        with open(os.path.join(out_dir, s["name"] + ".json"), "w") as f:
            json.dump({"scene": s, "prompts": prompts, "tasks": tasks}, f, indent=1)
            f.write("\n")


if __name__ == "__main__":
    main()
