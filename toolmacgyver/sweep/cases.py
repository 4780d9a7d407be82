"""What a sweep runs: one build per (scenario, robot, attachments, seed), parsed from the command line."""

from __future__ import annotations

import hashlib
import re
from dataclasses import asdict, dataclass
from typing import Any

from ..errors import InputError

ROBOTS: tuple[str, ...] = ("Panda", "Sawyer")
"""The default robots of a sweep; any robot with a MINK_ARM_IK config may be given."""


def _robots() -> tuple[str, ...]:
    from ..control.controller import available_robots  # imports robosuite: only once a case is made

    return available_robots()


ATTACHMENTS: tuple[str, ...] = ("known", "unknown")
#: More seeds than this in one sweep is almost certainly a typo (``0-100000``).
MAX_SEEDS = 100_000


@dataclass(frozen=True, kw_only=True)
class SweepCase:
    """One build of a sweep.

    Parameters
    ----------
    scenario : str
        A scenario name in ``tasks/`` or a spec path (it must exist on the host that runs the build).
    robot : str
        A robot with a MINK_ARM_IK config (:func:`toolmacgyver.control.controller.available_robots`).
    attachments : {"known", "unknown"}
    seed : int
        >= 0; seeds the placements, the segmentation and the fits: the same case gives the same build.
    max_attempts : int or None
        The build's attempt budget; the scenario's default when None.
    record : bool
        Write a rerun recording of the build (not part of the case's identity).
    predict : "off", "order" or "log" (True is "order")
        Build with the prediction (:attr:`toolmacgyver.build.BuildOptions.predict`); part of the identity.
    blind : bool
        Unknown attachments without looking for the magnets (``BuildOptions(see_magnets=False)``, the paper's
        setting); part of the identity.
    """

    scenario: str
    robot: str
    attachments: str
    seed: int
    max_attempts: int | None = None
    record: bool = False
    predict: str = "off"
    blind: bool = False

    def __post_init__(self) -> None:
        robots = _robots()
        if self.robot not in robots:
            raise InputError(f"robot {self.robot!r} is not one of {', '.join(robots)}")
        if self.attachments not in ATTACHMENTS:
            raise InputError(f"attachments {self.attachments!r} is not one of {', '.join(ATTACHMENTS)}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"seed must be a non-negative integer, got {self.seed!r}")
        if self.max_attempts is not None and (
            isinstance(self.max_attempts, bool)
            or not isinstance(self.max_attempts, int)
            or self.max_attempts < 1
        ):
            raise InputError(f"max_attempts must be a positive integer, got {self.max_attempts!r}")
        mode = {True: "order", False: "off"}[self.predict] if isinstance(self.predict, bool) else self.predict
        if mode not in ("off", "order", "log"):
            raise InputError(f"predict {self.predict!r} is not one of off, order, log")
        object.__setattr__(self, "predict", mode)
        if mode != "off" and self.attachments == "unknown":
            raise InputError("--predict needs known attachments; sweep --attachments known with it")
        if not isinstance(self.blind, bool):
            raise InputError(f"blind must be True or False, got {self.blind!r}")

    @property
    def key(self) -> str:
        """The case's identity in ``runs.jsonl``: a finished run with this key is not run again."""
        budget = "" if self.max_attempts is None else f"/max{self.max_attempts}"
        return f"{self.scenario}/{self.robot}/{self.mode}/seed{self.seed}{budget}"

    @property
    def group(self) -> tuple[str, str, str]:
        """The summary row this case counts in."""
        return (self.scenario, self.robot, self.mode)

    @property
    def mode(self) -> str:
        """The attachments as a row names them: ``known``, ``known+predict``, ``unknown``, ``unknown+blind`` ..."""
        blind = "+blind" if self.blind and self.attachments == "unknown" else ""
        return self.attachments + predict_suffix(self.predict) + blind

    @property
    def folder_name(self) -> str:
        """A file-system-safe name for the case's own output folder, unique per key (``a b.toml`` and
        ``a_b.toml`` read alike, so a short hash of the key follows)."""
        digest = hashlib.sha1(self.key.encode()).hexdigest()[:8]
        return f"{re.sub(r'[^A-Za-z0-9_.-]+', '_', self.key)[-80:]}-{digest}"

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SweepCase:
        return cls(**data)


def predict_suffix(mode) -> str:
    """How a sweep row and key name a build's prediction mode: ``""``, ``"+predict"`` or ``"+predict-log"``."""
    if isinstance(mode, bool) or mode is None:
        mode = "order" if mode else "off"
    return {"off": "", "order": "+predict", "log": "+predict-log"}[mode]


def scenario_key(scenario: str) -> str:
    """How a case names its scenario: the bare name for a spec in the scenario folder (``tasks/hammer.toml``
    and ``hammer`` are one scenario), else the spec's absolute path (the same file from any working folder)."""
    from ..scenario import scenario_dir, scenario_path

    path = scenario_path(scenario).resolve()
    folder = scenario_dir().resolve()
    return path.stem if path.parent == folder and path.suffix == ".toml" else str(path)


def parse_seeds(text: str) -> list[int]:
    """Seeds from ``"0-19"``, ``"3"`` or ``"0-4,10,12-13"``: sorted, without repeats.

    Raises
    ------
    InputError
        For anything else, a negative seed, a descending range, or more than :data:`MAX_SEEDS` seeds.
    """
    seeds: set[int] = set()
    for item in str(text).split(","):
        item = item.strip()
        match = re.fullmatch(r"(\d+)(?:\s*-\s*(\d+))?", item)
        if match is None:
            raise InputError(
                f"--seeds: {item!r} is not a seed or a range; give non-negative integers such as 0-19 or 0,3,5-7"
            )
        first = int(match.group(1))
        last = int(match.group(2)) if match.group(2) is not None else first
        if last < first:
            raise InputError(f"--seeds: range {item!r} runs backwards; write it as {last}-{first}")
        if last - first + 1 + len(seeds) > MAX_SEEDS:
            raise InputError(f"--seeds: {text!r} names more than {MAX_SEEDS} seeds")
        seeds.update(range(first, last + 1))
    return sorted(seeds)


def parse_choices(text: str, option: str, allowed: tuple[str, ...]) -> list[str]:
    """A comma-separated list of ``allowed`` values, in the order given, without repeats (case-insensitive)."""
    by_lower = {a.lower(): a for a in allowed}
    chosen: list[str] = []
    for item in str(text).split(","):
        value = by_lower.get(item.strip().lower())
        if value is None:
            raise InputError(f"{option}: {item.strip()!r} is not one of {', '.join(allowed)}")
        if value not in chosen:
            chosen.append(value)
    return chosen


def expand(
    scenarios: list[str],
    robots: list[str],
    attachments: list[str],
    seeds: list[int],
    *,
    max_attempts: int | None = None,
    record: bool = False,
    predict: str = "off",
    blind: bool = False,
) -> list[SweepCase]:
    """Every (scenario, robot, attachments, seed), grouped so that each summary row's runs are adjacent."""
    if not scenarios:
        raise InputError("a sweep needs at least one scenario (a shipped scenario name or a .toml path)")
    return [
        SweepCase(
            scenario=s,
            robot=r,
            attachments=a,
            seed=seed,
            max_attempts=max_attempts,
            record=record,
            predict=predict,
            blind=blind,
        )
        for s in scenarios
        for a in attachments
        for r in robots
        for seed in seeds
    ]
