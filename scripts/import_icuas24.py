#!/usr/bin/env python3
"""Write the project's data files from the ICUAS 2024 figures in ../shared/data/icuas24.

Run by hand when the figures change:  python3 scripts/import_icuas24.py [FIGURES_DIR]

It writes data/plant_models.toml and data/scenarios/*.toml in the project's own format
(see crates/sim/src/plant.rs and crates/sim/src/config.rs). The greenhouse layout
(data/greenhouse.toml) is written by hand, parametrically, and checked against
world_geometry_aabb.csv by the sim crate's tests.

Fruit bodies: the figures give each fruit mesh's axis-aligned box in the model frame and the
face it shows. A body crossing the slab ("both") becomes an ellipsoid inscribed in that box; a
half body ("+y" / "-y") becomes the half of an ellipsoid whose flat face lies on the box side
nearest the slab mid-plane, with its y semi-axis equal to the box's y size.
"""
import csv
import math
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
FIGS = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT.parent / "shared" / "data" / "icuas24"
SCENARIO_NAMES = {f"scenario_eval_{i}": f"eval_{i}" for i in range(1, 7)} | {"session_default": "default"}


def rows(name):
    with open(FIGS / name, newline="") as f:
        return list(csv.DictReader(f))


def num(x):
    v = round(float(x), 6)
    return "0.0" if v == 0 else repr(v)


def write_models():
    models = rows("plant_models.csv")
    fruits = rows("fruits_local.csv")
    out = [
        "# The 22 plant models of the ICUAS 2024 greenhouse (tomato_1..7, pepper_1..7, eggplant_1..7,",
        "# the empty `plant`), written by scripts/import_icuas24.py from the competition figures.",
        "#",
        "# Model frame: x along the plant width (1 m), y the slab normal (faces at y = +-0.05), z up;",
        "# the slab is centred at the origin. Each fruit body is an ellipsoid (`center`, `semi_axes`,",
        "# metres). `side = \"both\"`: the body crosses the slab and shows on both faces; `\"+y\"` /",
        "# `\"-y\"`: only the half on that side of the plane y = center.y exists. Bodies that share an",
        "# `id` are one physical fruit (eggplant_2's two halves) and count once.",
        "",
    ]
    for m in models:
        name = m["model"]
        out += ["[[model]]", f'name = "{name}"']
        if m["species"] != "empty":  # the bare `plant` model has no species
            out.append(f'species = "{m["species"]}"')
        body = [f for f in fruits if f["model"] == name]
        for f in body:
            cx, cy, cz = float(f["cx"]), float(f["cy"]), float(f["cz"])
            sx, sy, sz = float(f["sx"]), float(f["sy"]), float(f["sz"])
            side = f["visible_side"]
            if side == "both":
                center, semi = (cx, cy, cz), (sx / 2, sy / 2, sz / 2)
            elif side == "+y":
                center, semi = (cx, float(f["ymin"]), cz), (sx / 2, sy, sz / 2)
            elif side == "-y":
                center, semi = (cx, float(f["ymax"]), cz), (sx / 2, sy, sz / 2)
            else:
                raise SystemExit(f"unknown side {side!r} in {name}")
            out += [
                "[[model.fruit]]",
                f"id = {int(f['fruit_id'])}",
                f'side = "{side}"',
                f"center = [{', '.join(num(v) for v in center)}]",
                f"semi_axes = [{', '.join(num(v) for v in semi)}]",
            ]
        distinct = len({f["fruit_id"] for f in body})
        if distinct != int(m["n_fruits_distinct"]):
            raise SystemExit(f"{name}: {distinct} distinct fruits, figures say {m['n_fruits_distinct']}")
        out.append("")
    (ROOT / "data" / "plant_models.toml").write_text("\n".join(out))


def write_scenarios():
    beds = {int(b["bed_id"]): b for b in rows("beds.csv")}
    plants = rows("scenario_plants.csv")
    missions = {m["scenario"]: m for m in rows("scenario_missions.csv")}
    for src, name in SCENARIO_NAMES.items():
        mission = missions[src]
        out = [
            f"# ICUAS 2024 scenario `{name}` ({src}), written by scripts/import_icuas24.py.",
            "# Each plant stands in slot 0/1/2 of a bed (bed y-centre -1.5 / 0 / +1.5 m); `yaw` is the",
            "# model's rotation about z (radians): +1.5707 turns its +y face towards world -x.",
            f'name = "{name}"',
            "",
            "[mission]",
            f'plant = "{mission["species"]}"',
            f"beds = [{', '.join(mission['mission_beds'].split())}]",
            "",
        ]
        for p in plants:
            if p["scenario"] != src:
                continue
            bed = beds[int(p["bed_id"])]
            slot = int(p["slot_idx"])
            want = (float(bed["x_center"]), float(bed[f"slot_y_{slot}"]), float(bed["plant_center_z"]))
            got = (float(p["x"]), float(p["y"]), float(p["z"]))
            if max(abs(a - b) for a, b in zip(want, got)) > 1e-6:
                raise SystemExit(f"{src} {p['plant_name']}: pose {got} is not slot {slot} of bed {p['bed_id']}")
            out += [
                "[[plant]]",
                f"bed = {int(p['bed_id'])}",
                f"slot = {slot}",
                f'model = "{p["model"]}"',
                f"yaw = {num(p['yaw'])}",
                "",
            ]
        (ROOT / "data" / "scenarios" / f"{name}.toml").write_text("\n".join(out))


if __name__ == "__main__":
    write_models()
    write_scenarios()
    print(f"wrote data/plant_models.toml and {len(SCENARIO_NAMES)} scenarios from {FIGS}")
