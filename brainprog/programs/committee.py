"""A committee: several programs, each in its own stream, and one rule combining their saliency maps.

Each member is a program with its own skeleton parameters; the committee's saliency map is
:func:`~brainprog.ads.skeleton.combine_saliency` of the members' maps (the ``mean`` of the
max-normalised |SM|, or the mean ``rank``, optionally weighted), and its proto-object is taken
from that map as a single program's is, with the committee's own threshold. The JSON form is
``{"format": "brainprog-committee", "version": 1, "rule": ..., "weights": ..., "proto_threshold": ...,
"members": [program, ...], "meta": {...}}``, each member a program's JSON form; the text form is
a ``COMMITTEE = {...}`` line and one ``MEMBER = n`` block of Table 7 lines per member. Both are read
against the primitive whitelist like a single program; nothing is ever executed.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field

import numpy as np

from brainprog import __version__
from brainprog.ads import skeleton
from brainprog.ads.saliency import Detection, ImageTerminals, StreamParams, detection_from_saliency
from brainprog.programs.json_form import LoadedProgram, checked_meta, one_line, program_from_dict, program_to_dict
from brainprog.programs.run import saliency
from brainprog.programs.text_form import (
    ADS_LABEL,
    RESOLUTION_LABEL,
    meta_lines,
    params_line,
    program_from_text,
    summary_lines,
)
from brainprog.records import show_value

__all__ = [
    "FORMAT",
    "VERSION",
    "MAX_MEMBERS",
    "COMMITTEE_LABEL",
    "MEMBER_LABEL",
    "Committee",
    "committee_to_dict",
    "committee_from_dict",
    "committee_text",
    "committee_from_text",
    "is_committee_text",
]

FORMAT = "brainprog-committee"
VERSION = 1
MAX_MEMBERS = 64
"""Most members a committee file may hold."""
COMMITTEE_LABEL = "COMMITTEE"
"""Text-form line holding the rule, the weights and the proto-object threshold as JSON."""
MEMBER_LABEL = "MEMBER"
"""Text-form line ``MEMBER = n`` that starts member n's Table 7 lines."""
_KEYS = {"format", "version", "rule", "weights", "proto_threshold", "members", "meta"}


@dataclass
class Committee:
    """Members (programs with their skeleton parameters), the combination rule and weights, one proto-object.

    ``weights`` is None (all members count alike) or one non-negative number per member, with a
    positive sum; ``meta`` may hold the evaluation ``resolution`` as a program's does.
    """

    members: list[LoadedProgram]
    rule: str = "mean"
    weights: tuple[float, ...] | None = None
    proto_threshold: float = skeleton.PROTO_THRESHOLD
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        _check(self.members, self.rule, self.weights, self.proto_threshold)

    @property
    def params(self) -> StreamParams:
        """The parameters of the combined map's proto-object (only its threshold is the committee's own)."""
        return StreamParams(proto_threshold=self.proto_threshold)

    def summary(self) -> str:
        """One line: how many members, the rule, the weights (when given) and the proto-object threshold."""
        weights = "" if self.weights is None else f", weights {', '.join(f'{w:g}' for w in self.weights)}"
        return (
            f"a committee of {len(self.members)} programs, rule {self.rule}{weights}, "
            f"proto-object threshold {self.proto_threshold:g}"
        )

    def member_labels(self) -> list[str]:
        """Each member as its metadata names it: ``member 1 (fold 0, run 2, training F 0.714, test F 0.710)``."""
        labels = []
        for index, member in enumerate(self.members, 1):
            meta = member.meta
            where = [f"{key} {meta[key]}" for key in ("fold", "run") if meta.get(key) is not None]
            scores = [
                f"{label} {meta[key]:.3f}"
                for key, label in (("train_f", "training F"), ("test_f", "test F"))
                if isinstance(meta.get(key), (int, float)) and not isinstance(meta.get(key), bool)
            ]
            labels.append(f"member {index}" + (f" ({', '.join(where + scores)})" if where or scores else ""))
        return labels

    @property
    def reads_appearance(self) -> bool:
        return any(member.program.reads_appearance for member in self.members)

    def member_saliencies(self, rgb: np.ndarray) -> list[np.ndarray]:
        """Each member's saliency map of an HxWx3 uint8 RGB image; members with the same parameters share CMs."""
        terminals, memos = ImageTerminals(rgb), {}
        return [saliency(m.program, terminals, m.params, memo=memos.setdefault(m.params, {}))[0] for m in self.members]

    def detect(self, rgb: np.ndarray, *, all_maps: bool = False) -> Detection:
        """The combined saliency map and its proto-object; ``all_maps`` adds each member's share (m1, m2, ...)."""
        maps = self.member_saliencies(rgb)
        combined = skeleton.combine_saliency(maps, self.rule, self.weights)
        shares = (
            {f"m{i}": skeleton.member_map(sm, combined.shape, self.rule) for i, sm in enumerate(maps, 1)}
            if all_maps
            else {}
        )
        return detection_from_saliency(combined, rgb.shape[:2], self.params, shares)


def _check(members, rule, weights, threshold) -> None:
    """``ValueError`` saying what is wrong with a committee's parts."""
    if not members or len(members) > MAX_MEMBERS:
        raise ValueError(f"a committee has 1 to {MAX_MEMBERS} members, got {len(members)}")
    if rule not in skeleton.COMBINATION_RULES:
        raise ValueError(f"rule {show_value(rule)} is not one of {', '.join(skeleton.COMBINATION_RULES)}")
    if weights is not None:
        numbers = all(isinstance(w, (int, float)) and not isinstance(w, bool) for w in weights)
        if len(weights) != len(members) or not numbers or not all(math.isfinite(w) and w >= 0 for w in weights):
            raise ValueError(f"weights must be {len(members)} finite numbers >= 0, got {show_value(list(weights))}")
        if not sum(weights) > 0:
            raise ValueError("weights must not all be 0")
    if isinstance(threshold, bool) or not isinstance(threshold, (int, float)) or not 0.0 < threshold <= 1.0:
        raise ValueError(f"proto_threshold must lie in (0, 1], got {show_value(threshold)}")
    for index, member in enumerate(members, 1):
        if member.program.reads_appearance:
            raise ValueError(f"member {index} reads Iap, a taught appearance model's map; a committee cannot run it")


# --- the JSON form ----------------------------------------------------------------


def committee_to_dict(committee: Committee) -> dict:
    """The JSON-ready form of a committee."""
    return {
        "format": FORMAT,
        "version": VERSION,
        "rule": committee.rule,
        "weights": None if committee.weights is None else list(committee.weights),
        "proto_threshold": committee.proto_threshold,
        "members": [program_to_dict(m.program, params=m.params, meta=m.meta) for m in committee.members],
        "meta": committee.meta,
    }


def committee_from_dict(data) -> Committee:
    """Parse the JSON form of a committee; ``ValueError`` says what is wrong (and in which member)."""
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f'not a brainprog committee (missing "format": "{FORMAT}")')
    version = data.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise ValueError(f"invalid version {show_value(version)}")
    if version > VERSION:
        raise ValueError(f"written by a newer brainprog (committee format version {version}; this one reads {VERSION})")
    unknown = set(data) - _KEYS
    if unknown:
        raise ValueError(f"unknown key(s) {show_value(sorted(unknown))}")
    members = data.get("members")
    if not isinstance(members, list):
        raise ValueError('"members" must be a list of programs')
    if not 0 < len(members) <= MAX_MEMBERS:
        raise ValueError(f"a committee has 1 to {MAX_MEMBERS} members, got {len(members)}")
    loaded = []
    for index, member in enumerate(members, 1):
        try:
            loaded.append(program_from_dict(member))
        except ValueError as exc:
            raise ValueError(f"member {index}: {one_line(exc)}") from None
    weights = data.get("weights")
    if weights is not None and not isinstance(weights, list):
        raise ValueError(f'"weights" must be a list of numbers or null, got {show_value(weights)}')
    return Committee(
        loaded,
        rule=data.get("rule", "mean"),
        weights=None if weights is None else tuple(weights),
        proto_threshold=data.get("proto_threshold", skeleton.PROTO_THRESHOLD),
        meta=checked_meta(data.get("meta", {})),
    )


# --- the text form ----------------------------------------------------------------


def _settings(committee: Committee) -> dict:
    weights = None if committee.weights is None else list(committee.weights)
    return {"rule": committee.rule, "weights": weights, "proto_threshold": committee.proto_threshold}


def committee_text(committee: Committee, notes: list[list[str]] | None = None) -> str:
    """The readable form: a commented header, the ``COMMITTEE`` line, then each member's Table 7 lines.

    ``notes`` holds each member's simplification notes. Read back by :func:`committee_from_text`.
    """
    notes = notes or [[] for _ in committee.members]
    weights = committee.weights or (1,) * len(committee.members)
    rule = (
        "the mean of each member's |SM| divided by its maximum"
        if committee.rule == "mean"
        else "the mean of each member's |SM| ranks (dense, scaled to [0, 1])"
    )
    header = [
        f"brainprog {__version__} committee of {len(committee.members)} programs, papers/001 Table 7 form.",
        f"Saliency map: {rule}" + ("" if committee.weights is None else ", weighted") + " (a degenerate map abstains),",
        f"at the largest member map's size; proto-object threshold {committee.proto_threshold}.",
        "Edit a member and load the file back (brainprog show / detect / score --program FILE.txt).",
        *(f"meta {line}" for line in meta_lines(committee.meta)),
    ]
    lines = [*(f"# {line}" for line in header), f"{COMMITTEE_LABEL} = {json.dumps(_settings(committee))}"]
    resolution = committee.meta.get("resolution")
    if resolution is not None:
        lines.append(f"{RESOLUTION_LABEL} = {json.dumps(list(resolution))}")
    for index, (member, weight, member_notes) in enumerate(zip(committee.members, weights, notes), 1):
        lines += ["", f"# member {index}, weight {weight:g}: {params_line(member.params)}"]
        lines += [f"# {line}" for line in summary_lines(member.program)]
        lines += [f"# simplified: {n}" for n in member_notes] + [f"# meta {line}" for line in meta_lines(member.meta)]
        lines += [f"{MEMBER_LABEL} = {index}", *member.program.text_lines()]
        lines.append(f"{ADS_LABEL:<5} = {json.dumps(member.params.as_dict())}")
    return "\n".join(lines) + "\n"


_LABEL = re.compile(r"\s*([A-Z_]+)\s*=(.*)")


def is_committee_text(text: str) -> bool:
    """Whether a text-form file holds a committee (its first non-comment line is ``COMMITTEE = ...``)."""
    for line in text.splitlines():
        stripped = line.strip()
        if stripped and not stripped.startswith("#"):
            match = _LABEL.match(stripped)
            return match is not None and match[1] == COMMITTEE_LABEL
    return False


def committee_from_text(text: str) -> Committee:
    """Parse the text form of a committee; ``ValueError`` names the line (and member) and the problem."""
    settings, meta, blocks = None, {}, []
    for number, line in enumerate(text.splitlines(), 1):
        match = _LABEL.match(line)
        label = match[1] if match else None
        if label == MEMBER_LABEL:
            if match[2].strip() != str(len(blocks) + 1):
                raise ValueError(f"line {number}: expected {MEMBER_LABEL} = {len(blocks) + 1}")
            blocks.append((number, []))
        elif blocks:
            blocks[-1][1].append(line)
        elif label == COMMITTEE_LABEL:
            settings = _json_line(match[2], number, COMMITTEE_LABEL)
        elif label == RESOLUTION_LABEL:
            meta["resolution"] = _json_line(match[2], number, RESOLUTION_LABEL)
        elif line.strip() and not line.strip().startswith("#"):
            raise ValueError(f"line {number}: expected {COMMITTEE_LABEL}, {RESOLUTION_LABEL} or {MEMBER_LABEL} = 1")
    if not isinstance(settings, dict) or set(settings) - {"rule", "weights", "proto_threshold"}:
        raise ValueError(f"expected one line {COMMITTEE_LABEL} = {{rule, weights, proto_threshold}} (JSON)")
    members = []
    for start, lines in blocks:
        try:
            members.append(program_from_text("\n".join(lines)))
        except ValueError as exc:
            raise ValueError(f"member {len(members) + 1} (from line {start}): {one_line(exc)}") from None
    members = [program_to_dict(m.program, params=m.params, meta=m.meta) for m in members]
    return committee_from_dict({"format": FORMAT, "version": VERSION, **settings, "members": members, "meta": meta})


def _json_line(body: str, number: int, label: str):
    try:
        return json.loads(body)
    except ValueError as exc:
        raise ValueError(f"line {number} ({label}): not valid JSON ({one_line(exc)})") from None
