"""The page of current numbers, read from the checked-in results folders (``results/*/``).

No folder is named here: each is found by what it holds (an evolution's ``experiment.json`` and
``results.csv``, a comparison's ``compare.json``, a teach-and-track bench's ``means.csv``, ...), so
that renaming a folder changes the page and breaks nothing. Each number comes with the command that
produced it (an evolution's own record, else ``results/README.md``), the folder that holds it and
where and when it was recorded (as the folder records it). Every top-level folder is listed at the
end with the sections that show it.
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

REFERENCE_ROWS = (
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
"""The references of a teach-and-track ``means.csv`` shown beside its default taught tracker."""
OPENCV_TRACKERS = ("csrt", "kcf", "mil", "mosse")
TAUGHT = "taught"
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
FLOORS = ("frame centre", "frozen", "oracle")
"""Rows that do not look at the frame: their fps is not a tracker's and is not shown."""


def _f(value, digits: int = 3) -> str:
    return "–" if value is None or pd.isna(value) else f"{value:.{digits}f}"


def _expand(pattern: str) -> list[str]:
    """``a{1,2}_b{x,y}`` as its four names."""
    parts = re.split(r"\{([^}]*)\}", pattern)
    choices = [[p] if i % 2 == 0 else p.split(",") for i, p in enumerate(parts)]
    return ["".join(c) for c in itertools.product(*choices)]


def commands(root: Path) -> dict[str, str]:
    """``results/README.md``'s "produced by" cell for each folder pattern (``SEQ`` a wildcard)."""
    readme = root / "README.md"
    found = {}
    for line in readme.read_text(encoding="utf-8").splitlines() if readme.is_file() else ():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 2 or not cells[0].startswith("`"):
            continue
        for name in re.findall(r"`([^`]+)`", cells[0]):
            for folder in _expand(name.rstrip("/")):
                found[folder.replace("SEQ", "*")] = cells[1]
    return found


def command_for(folder: Path, root: Path, known: dict[str, str]) -> str:
    """The command that produced ``folder``: an evolution's from its record, else ``results/README.md``'s."""
    top = root / folder.relative_to(root).parts[0]  # a sweep's points are inside its folder
    record = _record(top)
    if record is not None:
        name = record["config"].get("name", "")
        points = [p.name for p in top.iterdir() if p.is_dir()]
        for config in sorted({name, *(name.removesuffix(f"-{point}") for point in points)}):  # a point: NAME-POINT
            if (root.parent / "experiments" / f"{config}.toml").is_file():
                verb = "chain" if (top / "chain.json").is_file() else "evolve"  # a chain also tracks
                return f"`brainprog {verb} experiments/{config}.toml --out {_rel(top, root)} --jobs {record['jobs']}`"
    relative = folder.relative_to(root).as_posix()
    for pattern, command in known.items():
        if fnmatch.fnmatch(relative, pattern) or relative.startswith(pattern + "/"):
            return command
    return "not listed in `results/README.md`"


def _record(folder: Path) -> dict | None:
    """The experiment record of an evolution folder, or of the first point of a sweep folder."""
    for path in (folder / "experiment.json", *sorted(folder.glob("*/experiment.json"))):
        if path.is_file():
            return json.loads(path.read_text(encoding="utf-8"))
    return None


def recorded(folder: Path) -> str:
    """Where and when ``folder`` says it was made: its experiment record, a ``machine`` entry or line."""
    record = _record(folder)
    if record is not None:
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
    return f"`{_rel(folder, root)}/` · {command_for(folder, root, known)} · recorded: {recorded(folder)}"


def _renamed(row: dict) -> dict:
    """A first scorer's tracking keys under today's names (its precision and error were the gaze point's)."""
    if any(key.startswith("otb_") or key.startswith("centroid_") for key in row):
        return row
    return {FIRST_SCORER_KEYS.get(key, key): value for key, value in row.items()}


def _field_conventions(row: dict) -> bool:
    """Scored by today's scorer (OTB box measures, DAVIS region measures), not the first scorer."""
    return "otb_success_auc" in row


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


class Folders:
    """The results folders under ``root``, found by what they hold, and the page's sections that name them."""

    def __init__(self, root: Path):
        self.root = root
        self.shown: dict[str, list[str]] = {}

    def find(self, pattern: str) -> list[Path]:
        """The folders holding a file matching ``pattern`` (at any depth), sorted."""
        return sorted({path.parent for path in self.root.glob(f"**/{pattern}")})

    def show(self, folder: Path, section: str) -> None:
        """Record that ``section`` shows ``folder`` (for the list of every folder)."""
        top = folder.relative_to(self.root).parts[0]
        if section not in self.shown.setdefault(top, []):
            self.shown[top].append(section)

    def evolutions(self) -> list[tuple[Path, dict]]:
        """Every finished evolution (``experiment.json`` beside ``results.csv``, sweep points too) and its config."""
        found = []
        for folder in self.find("experiment.json"):
            if (folder / "results.csv").is_file() and (folder / "baselines.csv").is_file():
                found.append((folder, json.loads((folder / "experiment.json").read_text(encoding="utf-8"))["config"]))
        return found


def _protocol(config: dict) -> str:
    """Which data an evolution ran on: the horses or DAVIS frames (its ``data`` section)."""
    data = config.get("data", {})
    if data.get("kind") == "frames":
        return "DAVIS frames"
    return "the horses" if "horse" in str(data.get("path", "")) else str(data.get("path", "other images"))


def _evolution_rows(folders: Folders) -> dict[str, list[dict]]:
    """Per protocol, one row per evolution folder: runs, test F, the references and what it changes."""
    rows: dict[str, list[dict]] = {}
    for folder, config in folders.evolutions():
        runs = pd.read_csv(folder / "results.csv")
        base = pd.read_csv(folder / "baselines.csv")
        gp = config.get("gp", {})
        rows.setdefault(_protocol(config), []).append(
            {
                "folder": folder,
                "runs": len(runs),
                "test_f": runs.test_f.mean(),
                "test_f_sd": runs.test_f.std(ddof=0),
                "itti": base.itti_test_f.mean(),
                "ellipse": base.ellipse_test_f.mean(),
                "classifier": base["pixel_classifier_test_f"].mean() if "pixel_classifier_test_f" in base else None,
                "centre_prior": bool(gp.get("centre_prior")),
                "objectives": list(gp.get("objectives") or ["f"]),
                **_committee_means(runs),
            }
        )
    return dict(sorted(rows.items(), key=lambda item: item[0] != "the horses"))  # papers/001's protocol first


def _committee_means(runs: pd.DataFrame) -> dict:
    """The mean ± σ over the folds of each fold's committee test F (``protocol.committee``), else None."""
    if "committee_test_f" not in runs:
        return {"committee": None, "committee_sd": None, "folds": None}
    per_fold = runs.groupby("fold").committee_test_f.first()
    return {"committee": per_fold.mean(), "committee_sd": per_fold.std(ddof=0), "folds": len(per_fold)}


def _note(row: dict) -> str:
    notes = []
    if row["centre_prior"]:
        notes.append("centre prior `CP` in the EFI")
    if "ms" in row["objectives"]:
        notes.append("two objectives: F and ms per frame")
    return "; ".join(notes)


def _evolution_section(folders: Folders, known: dict[str, str], protocol: str, rows: list[dict]) -> list[str]:
    title = f"Evolved programs on {protocol}"
    lines = [
        f"## {title}",
        "",
        "Mean ± σ over every run of every fold (`results.csv`); the references are the means over the folds",
        "of `baselines.csv`, scored on the same test folds. The best mean test F is in bold. With",
        "`protocol.committee`, each fold's committee of its own runs (chosen on its training images) is the",
        "folder's second row, its test F the mean ± σ over the folds.",
        "",
        "| folder | runs | test F | Itti-Koch | central ellipse | pixel classifier | |",
        "|---|---|---|---|---|---|---|",
    ]
    best = max(rows, key=lambda r: r["test_f"])
    tops = []
    for row in rows:
        test_f = f"{_f(row['test_f'])} ± {_f(row['test_f_sd'])}"
        if row is best:
            test_f = f"**{test_f}**"
        lines.append(
            f"| `{_rel(row['folder'], folders.root)}/` | {row['runs']} | {test_f} | {_f(row['itti'])} "
            f"| {_f(row['ellipse'])} | {_f(row['classifier'])} | {_note(row)} |"
        )
        if row["committee"] is not None:
            lines.append(
                f"| `{_rel(row['folder'], folders.root)}/`, committee per fold | {row['folds']} folds "
                f"| {_f(row['committee'])} ± {_f(row['committee_sd'])} | | | | greedy selection of each fold's runs |"
            )
        top = folders.root / row["folder"].relative_to(folders.root).parts[0]
        folders.show(top, title)
        if top not in tops:
            tops.append(top)
    return lines + ["", *(f"* {_where(top, folders.root, known)}" for top in tops)]


def _compare_section(folders: Folders, known: dict[str, str]) -> list[str]:
    lines = []
    for folder in folders.find("compare.json"):
        record = json.loads((folder / "compare.json").read_text(encoding="utf-8"))
        title = "Every method on the same data"
        folders.show(folder, title)
        lines += [
            f"## {title}",
            "",
            f"Images: the horse folds {record['ran']['folds']}; tracking: {len(record['ran']['sequences'])} DAVIS "
            "sequences, taught or fitted on frames 0–9 and scored from frame 10. "
            + _where(folder, folders.root, known),
            "",
            "| method | test F (mean ± σ over folds) | peak inside | " + " | ".join(TRACKING_COLUMNS.values()) + " |",
            "|---" * (len(TRACKING_COLUMNS) + 3) + "|",
        ]
        for row in record["rows"]:
            row = _renamed(row)
            test_f = f"{_f(row.get('test_f'))} ± {_f(row.get('test_f_sd'))}" if row.get("test_f") is not None else "–"
            cells = _tracking_cells(row["label"], row)
            lines.append(f"| {row['label']} | {test_f} | {_f(row.get('peak_inside'))} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def _teach_track_benches(folders: Folders) -> list[tuple[Path, pd.DataFrame]]:
    """Every teach-and-track bench (``means.csv`` beside ``per_sequence.csv``) and its means."""
    found = []
    for folder in folders.find("means.csv"):
        if (folder / "per_sequence.csv").is_file():
            found.append((folder, pd.read_csv(folder / "means.csv")))
    return found


def _teach_track_section(folders: Folders, known: dict[str, str], benches) -> list[str]:
    title = "Teach, then track: means over the DAVIS sequences"
    lines = [
        f"## {title}",
        "",
        "Each bench's `means.csv`: the default taught tracker (`taught`) and the references (OpenCV's trackers",
        "from the same box, the floors, the oracles); the other rows of each run are in the same file.",
    ]
    earlier = []
    for folder, means in benches:
        folders.show(folder, title)
        records = means.to_dict("records")
        if not any(_field_conventions(r) for r in records):
            earlier.append(folder)
            continue
        shown = [(r["tracker"], r) for r in records if r["tracker"] in (TAUGHT, *REFERENCE_ROWS)]
        lines += ["", f"### {folder.name}", "", _where(folder, folders.root, known), "", *_tracking_table(shown)]
        if len(means) > len(shown):
            lines += ["", f"and {len(means) - len(shown)} more variants in `{_rel(folder, folders.root)}/means.csv`."]
    if earlier:
        lines += ["", "Earlier runs, scored by the first scorer (a box tracker's centre against the mask centroid): "]
        lines[-1] += ", ".join(f"`{_rel(folder, folders.root)}/`" for folder in earlier) + "."
    return lines + [""]


def _tracking_cv_section(folders: Folders, known: dict[str, str]) -> list[str]:
    lines = []
    for folder in folders.find("tracking_cv.csv"):
        title = "Cross-validated tracking with the evolved programs (no teaching)"
        folders.show(folder, title)
        table = pd.read_csv(folder / "tracking_cv.csv")
        means = table.groupby("tracker", sort=False).mean(numeric_only=True).reset_index()
        lines += [
            f"## {title}",
            "",
            "Means over the sequences of `tracking_cv.csv`, each sequence tracked by its held-out fold's best "
            "program. " + _where(folder, folders.root, known),
            "",
            *_tracking_table([(r["tracker"], r) for r in means.to_dict("records")]),
            "",
        ]
    return lines


def _pareto_section(folders: Folders, known: dict[str, str]) -> list[str]:
    title = "Accuracy against speed"
    lines = []
    for folder in folders.find("cost_model.json"):
        if (folder / "experiment.json").is_file():
            cost = json.loads((folder / "cost_model.json").read_text(encoding="utf-8"))["validation"]
            folders.show(folder, title)
            lines.append(
                f"* The cost model's error on {cost['programs']} measured programs: median "
                f"{100 * cost['median_relative_error']:.1f} %, rank correlation {cost['rank_correlation']:.2f} "
                f"(`{_rel(folder, folders.root)}/cost_model.json`)."
            )
    for folder in folders.find("horses.json"):
        folders.show(folder, title)
        horses = json.loads((folder / "horses.json").read_text(encoding="utf-8"))["horses"]
        lines.append(
            f"* The front's {horses['front_members']} members span "
            + ", ".join(f"{lo}–{hi} fps at {size}" for size, (lo, hi) in horses["front_fps_range"].items())
            + f" (`{_rel(folder, folders.root)}/horses.json`)."
        )
    for folder in folders.find("pick_*.json"):
        folders.show(folder, title)
        lines += [
            "",
            f"`brainprog pick` for a frame budget (`{_rel(folder, folders.root)}/pick_*.json`):",
            "",
            "| budget | resolution | picked | its test F | measured fps |",
            "|---|---|---|---|---|",
        ]
        for path in sorted(folder.glob("pick_*.json")):
            pick = json.loads(path.read_text(encoding="utf-8"))
            picked = pick["picked"] or {}
            lines.append(
                f"| {pick['fps']:g} fps | {pick['resolution'][0]}x{pick['resolution'][1]} "
                f"| `{picked.get('program', '–')}` | {_f(picked.get('test_f'))} | {_f(picked.get('fps'), 1)} |"
            )
        lines += ["", _where(folder, folders.root, known)]
    taught = [
        path.parent for path in sorted(folders.root.glob("**/model.json")) if (path.parent / "summary.json").is_file()
    ]
    if taught:
        lines += ["", "Taught models and their tracking (`summary.json`):", ""]
        lines += _tracking_table(
            [(_rel(folder, folders.root), read_summary(folder / "summary.json")) for folder in taught]
        )
        for folder in taught:
            folders.show(folder, title)
        lines += ["", f"{_where(taught[0], folders.root, known)} (and the same for the others)"]
    return [f"## {title}", "", *lines, ""] if lines else []


def _peers_section(folders: Folders, known: dict[str, str]) -> list[str]:
    title = "A peer toolkit and attention-ranked keypoints"
    lines = []
    for folder in folders.find("kartezio.json"):
        folders.show(folder, title)
        kartezio = pd.DataFrame(json.loads((folder / "kartezio.json").read_text(encoding="utf-8")))
        lines += [
            "| system | test F on the horse folds (mean ± σ over folds) | image evaluations/s |",
            "|---|---|---|",
        ]
        for system in ("brainprog", "kartezio"):
            f = kartezio[f"{system}_test_f"]
            evals = kartezio[f"{system}_evals_per_s"].mean()
            lines.append(f"| {system} | {_f(f.mean())} ± {_f(f.std())} | {evals:.0f} |")
        lines += ["", _where(folder, folders.root, known), ""]
    for folder in folders.find("keypoints.json"):
        folders.show(folder, title)
        keypoints = pd.DataFrame(json.loads((folder / "keypoints.json").read_text(encoding="utf-8")))
        lines += [
            "Share of all ORB keypoints kept to retain half of the object's, pooled over the sequences:",
            "",
            "| saliency | uniform | S·(1−IOR) | S alone |",
            "|---|---|---|---|",
        ]
        for saliency, group in keypoints.groupby("saliency"):
            total = group["keypoints"].sum()
            shares = [group[key].sum() / total for key in ("uniform_0.5", "attention_0.5", "attention_no_ior_0.5")]
            lines.append(f"| {saliency} | " + " | ".join(_f(share) for share in shares) + " |")
        lines += ["", _where(folder, folders.root, known), ""]
    return [f"## {title}", "", *lines] if lines else []


def _headline(folders: Folders, known: dict[str, str], evolutions: dict[str, list[dict]], benches) -> list[str]:
    """The numbers in force, one row each, with the folder, the command and where and when."""
    rows = []
    for protocol, found in evolutions.items():
        single = [r for r in found if r["objectives"] == ["f"]]
        best = max(single or found, key=lambda r: r["test_f"])
        refs = f"Itti-Koch {_f(best['itti'])}, central ellipse {_f(best['ellipse'])}"
        if best["classifier"] is not None:
            refs += f", pixel classifier {_f(best['classifier'])}"
        what = f"Best evolved program on {protocol}: mean test F ({_note(best) or 'the papers’ primitive sets'})"
        rows.append((what, f"{_f(best['test_f'])} ± {_f(best['test_f_sd'])}", best["folder"]))
        rows.append((f"Its references on the same test folds, {protocol}", refs, best["folder"]))
        committees = [r for r in found if r["committee"] is not None]
        if committees:
            top = max(committees, key=lambda r: r["committee"])
            what = f"A committee of each fold's runs on {protocol}: mean test F over the folds ({_note(top)})"
            rows.append((what, f"{_f(top['committee'])} ± {_f(top['committee_sd'])}", top["folder"]))
        paper = [r for r in single if not r["centre_prior"]]
        if best["centre_prior"] and paper:
            other = max(paper, key=lambda r: r["test_f"])
            what = f"Best on {protocol} with the papers' primitive sets (no centre prior)"
            rows.append((what, f"{_f(other['test_f'])} ± {_f(other['test_f_sd'])}", other["folder"]))
    for folder, means in benches:
        records = {r["tracker"]: r for r in means.to_dict("records")}
        if TAUGHT not in records or not _field_conventions(records[TAUGHT]):
            continue
        taught = records[TAUGHT]
        opencv = [records[name] for name in OPENCV_TRACKERS if name in records]
        value = f"OTB AUC {_f(taught['otb_success_auc'])}, DAVIS J {_f(taught['davis_j'])}"
        if opencv:
            rival = max(opencv, key=lambda r: r["otb_success_auc"])
            value += f"; best OpenCV tracker ({rival['tracker']}) AUC {_f(rival['otb_success_auc'])}, "
            value += f"J {_f(rival['davis_j'])}"
        rows.append((f"Taught tracker, mean over the sequences: {folder.name}", value, folder))
    sources = list(dict.fromkeys(folder for _, _, folder in rows))
    lines = [
        "## Headline numbers",
        "",
        "Each number's source is listed under the table: its folder, the command that reproduces it, and",
        "where and when it was recorded.",
        "",
        "| what | number | source |",
        "|---|---|---|",
    ]
    for what, value, folder in rows:
        lines.append(f"| {what} | {value} | [{sources.index(folder) + 1}](#source-{sources.index(folder) + 1}) |")
        folders.show(folder, "Headline numbers")
    lines.append("")
    for number, folder in enumerate(sources, start=1):
        lines.append(
            f'{number}. <span id="source-{number}"></span>`{_rel(folder, folders.root)}/` · '
            f"{command_for(folder, folders.root, known)} · recorded: {recorded(folder)}"
        )
    return lines + [""]


def _every_folder(folders: Folders) -> list[str]:
    """Every top-level folder and the sections that show it; the others are in the archive."""
    lines = ["## Every results folder", "", "| folder | shown in |", "|---|---|"]
    for folder in sorted(p for p in folders.root.iterdir() if p.is_dir()):
        sections = folders.shown.get(folder.name)
        where = ", ".join(sections) if sections else "not on this page: see the [archive](archive.md)"
        lines.append(f"| `{_rel(folder, folders.root)}/` | {where} |")
    return lines + [""]


def markdown(root: Path) -> str:
    """The whole page for the results folder ``root``."""
    known = commands(root)
    folders = Folders(root)
    evolutions = _evolution_rows(folders)
    benches = _teach_track_benches(folders)
    sections = [
        "# Current results",
        "",
        "Generated from the checked-in results folders each time the site is built; the history of how",
        "these numbers were reached, with every caveat, is the dated [archive](archive.md)",
        "(`benchmarks/RESULTS.md`). Tracking folders written by the first scorer show its gaze measures",
        "under today's names: their precision@20px and error are the gaze point's against the mask centroid.",
        "Every number names its folder, the command that produced it (an evolution's own record, else",
        "`results/README.md`) and where and when it was recorded.",
        "",
        *_headline(folders, known, evolutions, benches),
    ]
    for protocol, rows in evolutions.items():
        sections += _evolution_section(folders, known, protocol, rows) + [""]
    sections += _compare_section(folders, known)
    if benches:
        sections += _teach_track_section(folders, known, benches)
    sections += _tracking_cv_section(folders, known)
    sections += _pareto_section(folders, known)
    sections += _peers_section(folders, known)
    sections += _every_folder(folders)
    return "\n".join(sections)


if __name__ == "__main__":
    print(markdown(Path(__file__).resolve().parents[2] / "results"), end="")
