#!/usr/bin/env python3
"""Write tests/fixtures/ from the competition figures and the Gazebo frames beside the checkout.

Run by hand when the figures change:  python3 scripts/make_fixtures.py [SHARED_DATA_DIR]
(default: ../shared/data). The tests read only what this writes, so a clone tests itself whole.

It writes, in the project's own TOML (as data/ is):
- tests/fixtures/icuas24/truths.toml: per scenario, the mission (species, beds, per-bed and total
  counts derived from the plant models) and every bed's count of every species;
- tests/fixtures/icuas24/plants.toml: where every plant of every scenario stands (model, bed,
  slot, position, yaw);
- tests/fixtures/icuas24/geometry.toml: the 105 static mesh boxes and the 27 beds' figures;
- tests/fixtures/icuas24/models.toml: the 22 plant models' fruit counts and fruit meshes;
- tests/fixtures/gazebo_frames/: the two Gazebo frames (PNG, copied byte for byte) and
  truth.toml, their counts.
"""
import csv
import pathlib
import shutil
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
SHARED = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT.parent / "shared" / "data"
FIGS = SHARED / "icuas24"
OUT = ROOT / "tests" / "fixtures"
NAMES = {f"scenario_eval_{i}": f"eval_{i}" for i in range(1, 7)} | {"session_default": "default"}
HEADER = "# Written by scripts/make_fixtures.py from {src}; do not edit by hand.\n"


def rows(name):
    with open(FIGS / name, newline="") as f:
        return list(csv.DictReader(f))


def num(x):
    v = round(float(x), 9)
    return "0.0" if v == 0 else repr(v)


def ints(text):
    return "[" + ", ".join(str(int(t)) for t in text.split()) + "]"


def truths():
    out = [HEADER.format(src="scenario_missions.csv and scenario_bed_counts.csv"), ""]
    out.append("# Each scenario's own mission: counts derived from the plant models (the organisers'")
    out.append("# files disagree for eval_1 and eval_2; see the fixtures README).")
    for r in rows("scenario_missions.csv"):
        out += [
            "[[mission]]",
            f'scenario = "{NAMES[r["scenario"]]}"',
            f'species = "{r["species"].lower()}"',
            f'beds = {ints(r["mission_beds"])}',
            f'per_bed = {ints(r["per_bed_counts_from_models"])}',
            f'total = {int(r["total_from_models"])}',
            "",
        ]
    out.append("# Every bed of every scenario: fruit per species.")
    for r in rows("scenario_bed_counts.csv"):
        out += [
            "[[bed]]",
            f'scenario = "{NAMES[r["scenario"]]}"',
            f'bed = {int(r["bed_id"])}',
            f'counts = [{int(r["tomato"])}, {int(r["pepper"])}, {int(r["eggplant"])}]',
            "",
        ]
    return "\n".join(out)


def plants():
    out = [HEADER.format(src="scenario_plants.csv"), ""]
    for r in rows("scenario_plants.csv"):
        out += [
            "[[plant]]",
            f'scenario = "{NAMES[r["scenario"]]}"',
            f'bed = {int(r["bed_id"])}',
            f'slot = {int(r["slot_idx"])}',
            f'model = "{r["model"]}"',
            f'position = [{num(r["x"])}, {num(r["y"])}, {num(r["z"])}]',
            f'yaw = {num(r["yaw"])}',
            "",
        ]
    return "\n".join(out)


def geometry():
    out = [HEADER.format(src="world_geometry_aabb.csv and beds.csv"), ""]
    out.append("# Every static mesh part of the greenhouse: its kind and axis-aligned box (min, max).")
    for r in rows("world_geometry_aabb.csv"):
        lo = ", ".join(num(r[k]) for k in ("xmin", "ymin", "zmin"))
        hi = ", ".join(num(r[k]) for k in ("xmax", "ymax", "zmax"))
        out += [
            "[[box]]",
            f'node = "{r["node"]}"',
            f'kind = "{r["kind"]}"',
            f"min = [{lo}]",
            f"max = [{hi}]",
            "",
        ]
    out.append("# The 27 beds: grid indices, the three plant slots' y, and the heights of the tray.")
    for r in rows("beds.csv"):
        out += [
            "[[bed]]",
            f'bed = {int(r["bed_id"])}',
            f'indices = [{r["column_idx"]}, {r["shelf_idx"]}, {r["level_idx"]}]',
            f'slot_y = [{num(r["slot_y_0"])}, {num(r["slot_y_1"])}, {num(r["slot_y_2"])}]',
            f'plant_center_z = {num(r["plant_center_z"])}',
            f'plant_zmin = {num(r["plant_zmin"])}',
            f'tray_zmin = {num(r["tray_zmin"])}',
            f'tray_rim_top_z = {num(r["tray_rim_top_z"])}',
            f'earth_top_z = {num(r["earth_top_z"])}',
            "",
        ]
    return "\n".join(out)


def models():
    out = [HEADER.format(src="plant_models.csv and fruits_local.csv"), ""]
    out.append("# The 22 plant models: distinct fruit, fruit meshes, fruit seen from each face.")
    for r in rows("plant_models.csv"):
        out += [
            "[[model]]",
            f'name = "{r["model"]}"',
            f'fruits = {int(r["n_fruits_distinct"])}',
            f'meshes = {int(r["n_fruit_meshes"])}',
            f'seen_from_plus_y = {int(r["n_seen_from_plus_y"])}',
            f'seen_from_minus_y = {int(r["n_seen_from_minus_y"])}',
            "",
        ]
    out.append("# Every fruit mesh in its model's frame: centre, box size, y extent, visible side.")
    for r in rows("fruits_local.csv"):
        out += [
            "[[fruit]]",
            f'model = "{r["model"]}"',
            f'id = {int(r["fruit_id"])}',
            f'center = [{num(r["cx"])}, {num(r["cy"])}, {num(r["cz"])}]',
            f'size = [{num(r["sx"])}, {num(r["sy"])}, {num(r["sz"])}]',
            f'y_range = [{num(r["ymin"])}, {num(r["ymax"])}]',
            f'side = "{r["visible_side"]}"',
            "",
        ]
    return "\n".join(out)


def gazebo():
    src = SHARED / "gazebo_frames"
    dst = OUT / "gazebo_frames"
    dst.mkdir(parents=True, exist_ok=True)
    for name in ("tomato", "eggplant"):
        for kind in ("color", "depth"):
            shutil.copyfile(src / f"{name}_{kind}.png", dst / f"{name}_{kind}.png")
    (dst / "truth.toml").write_text(
        HEADER.format(src="gazebo_frames/README.md")
        + "\n# Fruit on the nearest bed of each frame, [tomato, pepper, eggplant].\n"
        + "# The far pepper on the next shelf line and the yellow shelf wood must not count.\n"
        + "tomato = [3, 0, 0]\n"
        + "eggplant = [0, 0, 8]\n"
    )


def main():
    (OUT / "icuas24").mkdir(parents=True, exist_ok=True)
    (OUT / "icuas24" / "truths.toml").write_text(truths())
    (OUT / "icuas24" / "plants.toml").write_text(plants())
    (OUT / "icuas24" / "geometry.toml").write_text(geometry())
    (OUT / "icuas24" / "models.toml").write_text(models())
    gazebo()
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
