#!/usr/bin/env python3
"""A shear building with PIDs built in OpenSees (openseespy), for tests/opensees_building.rs.

Reads a building as JSON (argv[1]) and writes (argv[2]) what OpenSees assembles of it: the mass,
damping and stiffness matrices in pidlab's order of degrees of freedom (floors 1..N, then one
internal node per placement) and the undamped circular frequencies. The model is 1-D:

- floors are nodes with their masses, the ground a fixed node;
- each storey is a zeroLength spring (-doRayleigh 1), Rayleigh damping rayleigh(a0, a1, 0, 0)
  (a0 on the floor masses, a1 on the storey springs' stiffness: docs/model.md §9);
- each placement of n PIDs is OpenSees' own `inerter` element (-inertance n*b, -damp n*c_d)
  between its lower terminal and an internal node, with n*k_d as a zeroLength spring beside it
  (no Rayleigh), and the series spring n*k_s as a zeroLength spring (no Rayleigh) between the
  internal node and the other floor; "inerter-above" swaps the two ends.

The matrices come from the GimmeMCK integrator (printA), each node's equation from nodeDOFs; the
frequencies from eigen -fullGenLapack. With "record" ({"dt_s", "values_m_per_s2", "steps_per_sample"}),
also the floors' displacements relative to the ground under that ground acceleration
(UniformExcitation on a Path series, linear between samples) by Newmark's average acceleration at
dt_s / steps_per_sample, every sample: "u_m" (one list per floor).
"""
import json
import math
import sys

import openseespy.opensees as ops


def build(spec):
    ops.wipe()
    ops.model("basic", "-ndm", 1, "-ndf", 1)
    ground = 100000
    ops.node(ground, 0.0)
    ops.fix(ground, 1)
    masses = spec["masses_kg"]
    n = len(masses)
    for f, m in enumerate(masses, start=1):
        ops.node(f, 0.0)
        ops.mass(f, m)
    tags = {"mat": 0, "ele": 0}

    def next_tag(kind):
        tags[kind] += 1
        return tags[kind]

    def spring(i, j, k, rayleigh):
        mat = next_tag("mat")
        ops.uniaxialMaterial("Elastic", mat, k)
        ops.element("zeroLength", next_tag("ele"), i, j, "-mat", mat, "-dir", 1,
                    "-doRayleigh", 1 if rayleigh else 0)

    floor = lambda f: ground if f == 0 else f  # noqa: E731
    for s, k in enumerate(spec["stiffnesses_n_per_m"], start=1):
        spring(floor(s - 1), floor(s), k, True)
    internal = []
    for p, pl in enumerate(spec["placements"], start=1):
        z = 1000 + p
        internal.append(z)
        ops.node(z, 0.0)
        count = pl["count"]
        lower, upper = floor(pl["storey"] - 1), floor(pl["storey"])
        inerter_to, spring_to = (lower, upper) if pl["order"] == "inerter-below" else (upper, lower)
        ops.element("inerter", next_tag("ele"), inerter_to, z, "-dir", 1,
                    "-inertance", count * pl["inertance_kg"],
                    "-damp", count * pl["damping_n_s_per_m"])
        if pl["stiffness_n_per_m"] > 0.0:
            spring(inerter_to, z, count * pl["stiffness_n_per_m"], False)
        spring(spring_to, z, count * pl["series_stiffness_n_per_m"], False)
    a0, a1 = spec["rayleigh"]
    ops.rayleigh(a0, a1, 0.0, 0.0)
    return list(range(1, n + 1)) + internal


def matrix(order, m, c, k):
    ops.wipeAnalysis()
    ops.system("FullGeneral")
    ops.numberer("Plain")
    ops.constraints("Transformation")
    ops.algorithm("Linear")
    ops.integrator("GimmeMCK", m, c, k)
    ops.analysis("Transient")
    ops.analyze(1, 0.0)
    size = ops.systemSize()
    a = ops.printA("-ret")
    eq = [ops.nodeDOFs(tag)[0] for tag in order]
    return [[a[eq[i] * size + eq[j]] for j in range(len(order))] for i in range(len(order))]


def main():
    spec = json.load(open(sys.argv[1]))
    order = build(spec)
    out = {
        "m": matrix(order, 1.0, 0.0, 0.0),
        "c": matrix(order, 0.0, 1.0, 0.0),
        "k": matrix(order, 0.0, 0.0, 1.0),
    }
    ops.wipeAnalysis()
    ops.system("FullGeneral")
    ops.numberer("Plain")
    ops.constraints("Transformation")
    lam = ops.eigen("-fullGenLapack", len(order))
    out["omega_rad_per_s"] = sorted(math.sqrt(max(x, 0.0)) for x in lam)
    if "record" in spec:
        out["u_m"] = history(spec, order)
    json.dump(out, open(sys.argv[2], "w"))


def history(spec, order):
    rec = spec["record"]
    dt, values, per = rec["dt_s"], rec["values_m_per_s2"], rec["steps_per_sample"]
    floors = len(spec["masses_kg"])
    ops.wipeAnalysis()
    ops.timeSeries("Path", 1, "-dt", dt, "-values", *values)
    ops.pattern("UniformExcitation", 1, 1, "-accel", 1)
    ops.system("FullGeneral")
    ops.numberer("Plain")
    ops.constraints("Transformation")
    ops.algorithm("Linear")
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    u = [[0.0] for _ in range(floors)]
    for _ in range(len(values) - 1):
        for _ in range(per):
            if ops.analyze(1, dt / per) != 0:
                raise SystemExit("OpenSees: analyze failed")
        for f in range(floors):
            u[f].append(ops.nodeDisp(order[f], 1))
    return u


if __name__ == "__main__":
    main()
