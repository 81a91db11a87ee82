"""The trade-off the paper never shows: how much counterweight a decoupled
arm needs, and what its actuators then see, against the room it is given.

    python experiments/redesign_frontier.py [--out results/redesign_frontier] [--points 16]

For ``kr16_original`` (actuator map searched: it finds φ3 = q2 + q3) and the
2R arm it solves ``decoupled redesign`` at envelope radii r (a ball about
every moving link's joint) and records the optimal added mass and the
actuator inertias of that design. The bundled hand designs are marked at the
radius of their counterweights' centres (the optimum uses point masses; the
hand designs' steel spheres reach one sphere radius further, shown as a bar):

* ``kr16_decoupled``: two pairs of steel spheres on the KR 16's links 2, 3;
* ``2r_decoupled``: besides its counterweights it moves the arm onto the
  hub's mid-plane, so it is compared with the optimum for that centred arm
  (the 2R's parts with ``side_offset = 0`` and no counterweight), not with
  ``2r_coupled``; ``2r_coupled``'s own frontier is drawn too.

Writes ``frontier.png`` and ``frontier.json`` (every number) into --out and
prints the table. Exit status 1 if an optimum at a hand design's radius is
heavier than the hand design (beyond 1e-6: the 2R's hand design is optimal).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from decoupled.decoupling import check_decoupling
from decoupled.fileio import make_folder, write_text
from decoupled.models import kr16, spatial_2r
from decoupled.models.bundled import bundled_path
from decoupled.models.loading import load_model
from decoupled.redesign import redesign
from decoupled.redesign.design import moving_links


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("results/redesign_frontier"))
    parser.add_argument("--points", type=int, default=16, help="radii per arm")
    return parser.parse_args(argv)


def _moving_mass(model) -> float:
    return sum(model.plant.GetBodyByName(n).default_mass() for n in moving_links(model.plant))


def centred_2r(folder: Path) -> Path:
    """2r_coupled with link 2 replaced by the hub, arm and tool centred on
    the hub (``spatial_2r.arm_parts(side_offset=0)``): what the hand design
    adds its counterweights to."""
    tree = ET.parse(bundled_path("2r_coupled"))
    body = spatial_2r.arm_parts(side_offset=0.0)
    inertial = next(link for link in tree.getroot().findall("link")
                    if link.get("name") == "link_2").find("inertial")
    inertial.find("origin").set("xyz", " ".join(repr(float(x)) for x in body.com))
    inertial.find("mass").set("value", repr(float(body.mass)))
    I = body.inertia
    for key, (i, j) in {"ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1),
                        "iyz": (1, 2), "izz": (2, 2)}.items():
        inertial.find("inertia").set(key, repr(float(I[i, j])))
    path = folder / "2r_centred.urdf"
    tree.write(path, xml_declaration=True, encoding="unicode")
    return path


def frontier(model, radii) -> list[dict]:
    rows = []
    for radius in radii:
        result = redesign(model, envelope=float(radius))
        rows.append({"radius": float(radius), "feasible": result.feasible,
                     "added_mass": result.total_added_mass if result.feasible else None,
                     "actuator_inertias": list(result.actuator_inertias) or None,
                     "actuator_map": None if result.actuator_map is None
                     else result.actuator_map.matrix.tolist(),
                     "solve_time": result.solve_time})
    return rows


def hand_design(name, original, pairs) -> dict:
    model = load_model(name)
    report = check_decoupling(model.plant, model.actuator_map, samples=1000)
    return {"model": name, "decoupled": report.decoupled,
            "added_mass": _moving_mass(model) - _moving_mass(original),
            "centre_radius": max(math.hypot(p.setback, p.lateral_offset) for p in pairs),
            "outer_radius": max(math.hypot(p.setback, p.lateral_offset) + p.radius for p in pairs),
            "actuator_inertias": list(report.actuator_inertias)}


def plot(curves, hands, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from decoupled.plotting import save

    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex="col", constrained_layout=True)
    for column, arm in enumerate(("2R", "KR 16")):
        top, bottom = axes[0, column], axes[1, column]
        for label, rows, style in curves[arm]:
            ok = [r for r in rows if r["feasible"]]
            r = [row["radius"] for row in ok]
            top.plot(r, [row["added_mass"] for row in ok], style, label=label)
            inertias = np.array([row["actuator_inertias"] for row in ok])
            if style == "-":
                for i in range(inertias.shape[1]):
                    bottom.plot(r, inertias[:, i], label=f"optimum: actuator {i + 1}")
        hand = hands[arm]
        top.errorbar([hand["centre_radius"]], [hand["added_mass"]],
                     xerr=[[0], [hand["outer_radius"] - hand["centre_radius"]]], fmt="k*",
                     ms=11, capsize=3, label=f"hand design ({hand['model']})")
        for i, inertia in enumerate(hand["actuator_inertias"]):
            bottom.plot([hand["centre_radius"]], [inertia], "k*", ms=10,
                        label="hand design" if i == 0 else None)
        top.set_yscale("log")
        bottom.set_yscale("log")
        top.set_ylabel("optimal added mass (kg)")
        bottom.set_ylabel("actuator inertia (kg·m²)")
        bottom.set_xlabel("envelope radius about each joint (m)")
        top.set_title(f"{arm}: lightest decoupling counterweights", fontsize=10)
        for ax in (top, bottom):
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
    save(fig, path)


def main(argv=None) -> int:
    args = parse_args(argv)
    out = make_folder(args.out)
    hand_kr16 = hand_design("kr16_decoupled", load_model("kr16_original"),
                            (kr16.redesign().counterweight_2, kr16.redesign().counterweight_3))
    centred_path = centred_2r(Path(tempfile.mkdtemp(prefix="redesign_frontier_")))
    hand_2r = hand_design("2r_decoupled", load_model(centred_path),
                          (spatial_2r.design().counterweight,))
    kr16_radii = np.geomspace(0.3, 1.5, args.points)
    two_r_radii = np.geomspace(0.05, 0.5, args.points)
    curves = {
        "KR 16": [("optimum, kr16_original", frontier(load_model("kr16_original"),
                                                      np.union1d(kr16_radii, [0.72])), "-")],
        "2R": [("optimum, centred arm (hand design's start)",
                frontier(load_model(centred_path), two_r_radii), "-"),
               ("optimum, 2r_coupled (arm on the hub's side)",
                frontier(load_model("2r_coupled"), two_r_radii), "--")],
    }
    hands = {"KR 16": hand_kr16, "2R": hand_2r}
    at_hand = {arm: redesign(load_model(centred_path) if arm == "2R" else "kr16_original",
                             envelope=hands[arm]["centre_radius"]) for arm in hands}
    plot(curves, hands, out / "frontier.png")

    document = {"hand_designs": hands, "curves": {arm: {label: rows for label, rows, _ in c}
                                                  for arm, c in curves.items()},
                "optimum_at_hand_radius": {arm: {"radius": hands[arm]["centre_radius"],
                                                 "added_mass": r.total_added_mass,
                                                 "actuator_inertias": list(r.actuator_inertias)}
                                           for arm, r in at_hand.items()}}
    write_text(out / "frontier.json", json.dumps(document, indent=2))

    for arm, arm_curves in curves.items():
        for label, rows, _ in arm_curves:
            print(f"\n{arm}, {label}\n  r (m)   added (kg)   actuator inertias (kg·m²)")
            for row in rows:
                inertias = ", ".join(f"{i:.4g}" for i in row["actuator_inertias"] or [])
                mass = f"{row['added_mass']:10.4g}" if row["feasible"] else "infeasible"
                print(f"  {row['radius']:.3f}  {mass}   {inertias}")
    ok = True
    for arm, hand in hands.items():
        optimum = at_hand[arm]
        print(f"\n{arm}: hand design {hand['model']} adds {hand['added_mass']:.4g} kg "
              f"(centres at {hand['centre_radius']:.3f} m, spheres out to "
              f"{hand['outer_radius']:.3f} m), inertias "
              f"{', '.join(f'{i:.4g}' for i in hand['actuator_inertias'])} kg·m²; the optimum "
              f"in a ball of {hand['centre_radius']:.3f} m adds {optimum.total_added_mass:.4g} kg, "
              f"inertias {', '.join(f'{i:.4g}' for i in optimum.actuator_inertias)} kg·m²")
        # The optimum may equal a hand design that is optimal (the 2R's is) but
        # never be heavier, beyond the solver's tolerance.
        ok &= optimum.total_added_mass <= hand["added_mass"] * (1 + 1e-6)
    print(f"\nwrote {out / 'frontier.png'} and {out / 'frontier.json'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
