"""The page of current numbers, read from the checked-in results folders (``results/*/``).

Each number comes with the command that produced it (from ``results/README.md``), the folder
that holds it and where and when it was recorded (as the folder records it).
"""

from __future__ import annotations

import fnmatch
import itertools
import json
import re
from datetime import UTC, datetime
from pathlib import Path

import pandas as pd

from brainprog.tracking.outputs import FIRST_SCORER_KEYS, read_summary

TEACH_TRACK_ROWS = (
    "taught",
    "csrt",
    "kcf",
    "mil",
    "mosse",
    "frozen box",
    "frame centre",
    "oracle: truth box",
    "oracle: truth centroid",
    "oracle: truth mask",
)
"""The rows of a teach_track ``means.csv`` shown here (the default taught tracker and the references)."""
TRACKING_COLUMNS = {
    "otb_precision_20px": "OTB precision@20px",
    "otb_success_auc": "OTB success AUC",
    "davis_j": "DAVIS J",
    "davis_f": "DAVIS F",
    "inside_rate": "gaze inside",
    "centroid_precision_20px": "gaze centroid precision@20px",
    "fps": "fps",
}
"""Tracking keys shown, by today's name (first-scorer keys are renamed, see ``brainprog.tracking.outputs``)."""


def _f(value, digits: int = 3) -> str:
    return "–" if value is None or pd.isna(value) else f"{value:.{digits}f}"


def _expand(pattern: str) -> list[str]:
    """``a{1,2}_b{x,y}`` as its four names."""
    parts = re.split(r"\{([^}]*)\}", pattern)
    choices = [[p] if i % 2 == 0 else p.split(",") for i, p in enumerate(parts)]
    return ["".join(c) for c in itertools.product(*choices)]


def commands(root: Path) -> dict[str, str]:
    """``results/README.md``'s "produced by" cell for each folder pattern (``SEQ`` a wildcard)."""
    found = {}
    for line in (root / "README.md").read_text(encoding="utf-8").splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 2 or not cells[0].startswith("`"):
            continue
        for name in re.findall(r"`([^`]+)`", cells[0]):
            for folder in _expand(name.rstrip("/")):
                found[folder.replace("SEQ", "*")] = cells[1]
    return found


def command_for(folder: str, known: dict[str, str]) -> str:
    """The command that produced ``folder`` (a path under results/), or a note that none is listed."""
    for pattern, command in known.items():
        if fnmatch.fnmatch(folder, pattern) or folder.startswith(pattern + "/"):
            return command
    return "not listed in `results/README.md`"


def recorded(folder: Path) -> str:
    """Where and when ``folder`` says it was made: its experiment record, a ``machine`` entry or line."""
    experiment = next(iter(sorted(folder.glob("*/experiment.json"))), folder / "experiment.json")
    if (folder / "experiment.json").is_file():
        experiment = folder / "experiment.json"
    if experiment.is_file():
        record = json.loads(experiment.read_text(encoding="utf-8"))
        day = datetime.fromtimestamp(record["finished"], UTC).date().isoformat()
        versions = record["versions"]
        return f"{day}, {versions['platform']}, Python {versions['python']}, --jobs {record['jobs']}"
    for path in sorted(folder.glob("*.json")):
        record = json.loads(path.read_text(encoding="utf-8"))
        if isinstance(record, dict) and isinstance(record.get("machine"), str):
            return record["machine"]
    for path in sorted(folder.glob("*.md")):
        match = re.search(r"^machine: ([^;\n]+)", path.read_text(encoding="utf-8"), flags=re.M | re.I)
        if match:
            return match.group(1)
    for path in sorted(folder.glob("*.json")):
        record = json.loads(path.read_text(encoding="utf-8"))
        if isinstance(record, dict) and "versions" in record:
            return f"date not recorded; {record['versions']['platform']}, source commit {record['source_commit'][:7]}"
    for path in sorted(folder.glob("*.log")):
        return f"not recorded in the folder (`{path.name}` has no date or machine)"
    return "not recorded"


def _rel(path: Path, root: Path) -> str:
    return path.relative_to(root.parent).as_posix()


def _where(folder: Path, root: Path, known: dict[str, str]) -> str:
    name = folder.relative_to(root).as_posix()
    return f"`{_rel(folder, root)}/` · {command_for(name, known)} · recorded: {recorded(folder)}"


def _renamed(row: dict) -> dict:
    """A first scorer's tracking keys under today's names (its precision and error were the gaze point's)."""
    if any(key.startswith("otb_") or key.startswith("centroid_") for key in row):
        return row
    return {FIRST_SCORER_KEYS.get(key, key): value for key, value in row.items()}


def _tracking_table(rows: list[tuple[str, dict]]) -> list[str]:
    lines = ["| tracker | " + " | ".join(TRACKING_COLUMNS.values()) + " |", "|---" * (len(TRACKING_COLUMNS) + 1) + "|"]
    for label, row in rows:
        lines.append(f"| {label} | " + " | ".join(_tracking_cells(label, row)) + " |")
    return lines


def _tracking_cells(label: str, row: dict) -> list[str]:
    row = _renamed(row)
    floor = any(word in label.lower() for word in FLOORS)
    return [
        "–" if key == "fps" and floor else _f(row.get(key), 0 if key in ("fps", "centroid_error_px") else 3)
        for key in TRACKING_COLUMNS
    ]


ROLES = {
    "horse_5fold_prior": "**the current program** (centre prior in the EFI)",
    "horse_5fold_long": "the best without the centre prior",
    "horse_5fold_pareto": "two objectives: F and ms per frame",
}
"""What the current folders of the horse protocol stand for; the others are earlier protocols (see the archive)."""
CURRENT_TEACH_TRACK = {
    "otb_davis_teach10_seed2027_levers": "taught on frames 0–9 (masks), scored from frame 10; with the levers",
    "otb_davis_teach10_seed2028": "the same with seed 2028 (the taught tracker alone)",
    "otb_davis_box1_seed2027": "taught from one box drawn on frame 0, scored from frame 1",
    "otb_davis_box1_seed2027_levers": "the same, its levers (the taught tracker alone)",
    "otb_davis_teach1_seed2027": "taught on frame 0's mask, scored from frame 1",
}
"""The teach_track runs scored in the field's conventions; the earlier ones used the first scorer."""
FLOORS = ("frame centre", "frozen", "oracle")
"""Rows that do not look at the frame: their fps is not a tracker's and is not shown."""


def experiments(root: Path, prefix: str) -> list[Path]:
    """Every evolution folder (``experiment.json`` beside ``results.csv``) under ``root/prefix*``, sweep points too."""
    found = root.glob(f"{prefix}*/**/experiment.json")
    return sorted(p.parent for p in found if (p.parent / "results.csv").is_file())


def _evolution_section(root: Path, known: dict[str, str], title: str, prefix: str) -> list[str]:
    lines = [
        f"## {title}",
        "",
        "Mean ± σ over every run of every fold (`results.csv`); the references are the means over the folds",
        "of `baselines.csv`, scored on the same test folds.",
        "",
        "| folder | runs | test F | Itti-Koch | central ellipse | pixel classifier | |",
        "|---|---|---|---|---|---|---|",
    ]
    tops = []
    for folder in experiments(root, prefix):
        runs = pd.read_csv(folder / "results.csv")
        base = pd.read_csv(folder / "baselines.csv")
        classifier = base["pixel_classifier_test_f"].mean() if "pixel_classifier_test_f" in base else None
        top = folder.relative_to(root).parts[0]
        role = ROLES.get(folder.name, "earlier protocol" if prefix == "horse" else "")
        test_f = f"{_f(runs.test_f.mean())} ± {_f(runs.test_f.std(ddof=0))}"
        lines.append(
            f"| `{_rel(folder, root)}/` | {len(runs)} | {test_f} "
            f"| {_f(base.itti_test_f.mean())} | {_f(base.ellipse_test_f.mean())} | {_f(classifier)} | {role} |"
        )
        if top not in tops:
            tops.append(top)
    return lines + ["", *(f"* {_where(root / top, root, known)}" for top in tops)]


def _compare_section(root: Path, known: dict[str, str]) -> list[str]:
    folder = root / "compare"
    record = json.loads((folder / "compare.json").read_text(encoding="utf-8"))
    lines = [
        "## Every method on the same data",
        "",
        f"Images: the horse folds {record['ran']['folds']}; tracking: {len(record['ran']['sequences'])} DAVIS "
        "sequences, taught or fitted on frames 0–9 and scored from frame 10. " + _where(folder, root, known),
        "",
        "| method | test F (mean ± σ over folds) | peak inside | " + " | ".join(TRACKING_COLUMNS.values()) + " |",
        "|---" * (len(TRACKING_COLUMNS) + 3) + "|",
    ]
    for row in record["rows"]:
        row = _renamed(row)
        test_f = f"{_f(row.get('test_f'))} ± {_f(row.get('test_f_sd'))}" if row.get("test_f") is not None else "–"
        cells = _tracking_cells(row["label"], row)
        lines.append(f"| {row['label']} | {test_f} | {_f(row.get('peak_inside'))} | " + " | ".join(cells) + " |")
    return lines


def _teach_track_section(root: Path, known: dict[str, str]) -> list[str]:
    lines = [
        "## Teach, then track: means over the 15 DAVIS sequences",
        "",
        "Each folder's `means.csv`: the default taught tracker and the references (OpenCV's trackers from the",
        "same box, the floors, the oracles); the other rows of each run are in the same file.",
    ]
    for name, what in CURRENT_TEACH_TRACK.items():
        folder = root / "teach_track" / name
        if not (folder / "means.csv").is_file():
            continue
        means = pd.read_csv(folder / "means.csv")
        shown = [(r["tracker"], r) for r in means.to_dict("records") if r["tracker"] in TEACH_TRACK_ROWS]
        lines += ["", f"### {name}", "", f"{what[0].upper()}{what[1:]}.", "", _where(folder, root, known)]
        lines += ["", *_tracking_table(shown)]
        if len(means) > len(shown):
            lines += ["", f"and {len(means) - len(shown)} more variants in `{_rel(folder, root)}/means.csv`."]
    earlier = sorted(p.name for p in (root / "teach_track").iterdir() if p.name not in CURRENT_TEACH_TRACK)
    lines += ["", "Earlier runs, scored by the first scorer (a box tracker's centre against the mask centroid): "]
    lines[-1] += ", ".join(f"`results/teach_track/{name}/`" for name in earlier) + "."
    return lines


def _davis_frames_section(root: Path, known: dict[str, str]) -> list[str]:
    folder = root / "davis_frames"
    table = pd.read_csv(folder / "tracking_cv.csv")
    means = table.groupby("tracker", sort=False).mean(numeric_only=True).reset_index()
    return [
        "## Cross-validated tracking with the evolved programs (no teaching)",
        "",
        "Means over the sequences of `tracking_cv.csv`, each sequence tracked by its held-out fold's best program. "
        + _where(folder, root, known),
        "",
        *_tracking_table([(r["tracker"], r) for r in means.to_dict("records")]),
    ]


def _pareto_section(root: Path, known: dict[str, str]) -> list[str]:
    folder = root / "pareto_benchmarks"
    horses = json.loads((folder / "horses.json").read_text(encoding="utf-8"))["horses"]
    cost = json.loads((root / "horse_5fold_pareto" / "cost_model.json").read_text(encoding="utf-8"))["validation"]
    lines = [
        "## Accuracy against speed",
        "",
        f"* The cost model's error on {cost['programs']} measured programs: median "
        f"{100 * cost['median_relative_error']:.1f} %, rank correlation {cost['rank_correlation']:.2f} "
        f"(`results/horse_5fold_pareto/cost_model.json`).",
        f"* The front's {horses['front_members']} members span "
        + ", ".join(f"{lo}–{hi} fps at {size}" for size, (lo, hi) in horses["front_fps_range"].items())
        + " (`results/pareto_benchmarks/horses.json`).",
        "",
        "`brainprog pick` for a frame budget (`pick_*.json`):",
        "",
        "| budget | resolution | picked | its test F | measured fps |",
        "|---|---|---|---|---|",
    ]
    for path in sorted(folder.glob("pick_*.json")):
        pick = json.loads(path.read_text(encoding="utf-8"))
        picked = pick["picked"] or {}
        lines.append(
            f"| {pick['fps']:g} fps | {pick['resolution'][0]}x{pick['resolution'][1]} | `{picked.get('program', '–')}` "
            f"| {_f(picked.get('test_f'))} | {_f(picked.get('fps'), 1)} |"
        )
    lines += ["", _where(folder, root, known), "", "Taught with one objective (`so`) and two (`mo`):", ""]
    rows = []
    for path in sorted((root / "pareto_teach").glob("*/summary.json")):
        rows.append((path.parent.name, read_summary(path)))
    lines += _tracking_table(rows)
    lines += ["", _where(root / "pareto_teach" / rows[0][0], root, known).replace(rows[0][0], "SEQ_{so,mo}")]
    return lines


def _peers_section(root: Path, known: dict[str, str]) -> list[str]:
    kartezio = pd.DataFrame(json.loads((root / "kartezio" / "kartezio.json").read_text(encoding="utf-8")))
    keypoints = pd.DataFrame(json.loads((root / "keypoints" / "keypoints.json").read_text(encoding="utf-8")))
    lines = [
        "## A peer toolkit and attention-ranked keypoints",
        "",
        "| system | test F on the horse folds (mean ± σ over folds) | image evaluations/s |",
        "|---|---|---|",
    ]
    for system in ("brainprog", "kartezio"):
        f = kartezio[f"{system}_test_f"]
        lines.append(f"| {system} | {_f(f.mean())} ± {_f(f.std())} | {kartezio[f'{system}_evals_per_s'].mean():.0f} |")
    lines += [
        "",
        _where(root / "kartezio", root, known),
        "",
        "Share of all ORB keypoints kept to retain half of the object's, pooled over the sequences:",
        "",
        "| saliency | uniform | S·(1−IOR) | S alone |",
        "|---|---|---|---|",
    ]
    for saliency, group in keypoints.groupby("saliency"):
        share = {key: group[key].sum() / group["keypoints"].sum() for key in ("uniform_0.5", "attention_0.5")}
        alone = group["attention_no_ior_0.5"].sum() / group["keypoints"].sum()
        lines.append(f"| {saliency} | {_f(share['uniform_0.5'])} | {_f(share['attention_0.5'])} | {_f(alone)} |")
    return lines + ["", _where(root / "keypoints", root, known)]


def markdown(root: Path) -> str:
    """The whole page for the results folder ``root``."""
    known = commands(root)
    sections = [
        "# Current results",
        "",
        "Generated from the checked-in results folders each time the site is built; the history of how",
        "these numbers were reached, with every caveat, is the dated [archive](archive.md)",
        "(`benchmarks/RESULTS.md`). Tracking folders written by the first scorer show its gaze measures",
        "under today's names: their precision@20px and error are the gaze point's against the mask centroid.",
        "Every line names the folder, the command that produced it (`results/README.md`) and where and",
        "when it was recorded.",
        "",
    ]
    sections += _evolution_section(root, known, "Evolved programs on the horses", "horse") + [""]
    sections += _evolution_section(root, known, "Evolved programs on DAVIS frames", "davis") + [""]
    for section in (
        _compare_section,
        _teach_track_section,
        _davis_frames_section,
        _pareto_section,
        _peers_section,
    ):
        sections += section(root, known) + [""]
    return "\n".join(sections)


if __name__ == "__main__":
    print(markdown(Path(__file__).resolve().parents[2] / "results"), end="")
