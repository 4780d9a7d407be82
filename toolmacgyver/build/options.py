"""How to run a build: :class:`BuildOptions` and the loop's constants."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from ..errors import InputError

AttachmentMode = Literal["known", "unknown"]
PredictMode = Literal["off", "order", "log"]
PREDICT_MODES = ("off", "order", "log")


def predict_mode(value) -> PredictMode:
    """A prediction mode from ``value``: one of :data:`PREDICT_MODES`, or True ("order") / False ("off").

    Raises
    ------
    InputError
        For anything else.
    """
    mode = {True: "order", False: "off"}[value] if isinstance(value, bool) else value
    if mode not in PREDICT_MODES:
        raise InputError(f"predict must be one of {', '.join(PREDICT_MODES)} (or True, False), got {value!r}")
    return mode


#: The grip site waits here while the camera looks: above the robot's side of the table, out of view [m],
#: relative to the table top's centre.
PARK_OFFSET = (-0.36, 0.0, 0.45)
#: Control steps the scene settles for after parking, before the camera looks (a park that is already in
#: place steps nothing, and the parts would be seen still dropping onto the table).
SETTLE_STEPS = 10
#: Points sampled on each reference component for fitting and alignment.
REFERENCE_POINTS = 2000
#: With unknown attachments each construction takes several attempts (one per place tried), so the default
#: attempt budget is the scenario's ``max_attempts`` times this.
UNKNOWN_ATTEMPTS_FACTOR = 8


@dataclass(frozen=True)
class BuildOptions:
    """How to run a build.

    Attributes
    ----------
    robot : str
        A robot with a MINK_ARM_IK config in ``controllers/`` (``"Panda"``, ``"Sawyer"``).
    attachments : "known" or "unknown"
        Whether the planner knows where the magnets are (paper, section V.B).
    seed : int
        Seeds the part placements, the segmentation's RANSAC and the fits.
    max_attempts : int or None
        Attempts before giving up; the scenario's ``[build] max_attempts`` when None.
    out_dir : Path
        Where ``attempts.jsonl`` and ``summary.json`` go.
    predict : "off", "order" or "log" (True is "order", False "off")
        ``"order"``: predict each construction's outcome before building (:mod:`toolmacgyver.predict`) and try
        those predicted to work first; ``"log"``: predict and log beside each attempt, but build in the
        ranking's order (to measure the prediction on the constructions the ranking alone tries). Known
        attachments; with unknown ones nothing is predicted yet.
    density : float
        [kg/m^3] the parts' density the prediction assumes (the camera does not see mass).
    see_magnets : bool
        Unknown attachments: before building, look at the parts from around the table for the magnets on
        them (:func:`toolmacgyver.build.scene.look_for_magnets`) and try the places at those first. False is
        the paper's setting, where nothing tells the robot where the magnets are but trying.
    """

    robot: str = "Panda"
    attachments: AttachmentMode = "known"
    seed: int = 0
    max_attempts: int | None = None
    out_dir: Path = Path("logs/build")
    predict: PredictMode = "off"
    density: float = 600.0  # toolmacgyver.predict.DEFAULT_DENSITY (not imported here: it loads MuJoCo)
    see_magnets: bool = True

    def __post_init__(self) -> None:
        from ..control.controller import available_robots

        robots = available_robots()
        if self.robot not in robots:
            raise InputError(
                f"robot {self.robot!r} has no MINK_ARM_IK controller config; robots with one: {', '.join(robots)}"
            )
        if self.attachments not in ("known", "unknown"):
            raise InputError(f"attachments must be 'known' or 'unknown', got {self.attachments!r}")
        if self.max_attempts is not None and (
            not isinstance(self.max_attempts, int) or self.max_attempts < 1
        ):
            raise InputError(f"max_attempts must be a positive integer, got {self.max_attempts!r}")
        mode = predict_mode(self.predict)
        object.__setattr__(self, "predict", mode)
        if mode != "off" and self.attachments == "unknown":
            raise InputError(
                "the prediction needs known attachments (with unknown ones no rating or polarity is told to "
                "predict with); use --attachments known, or drop --predict"
            )
        if (
            isinstance(self.density, bool)
            or not isinstance(self.density, int | float)
            or not 0 < self.density < float("inf")
        ):
            raise InputError(f"density must be a positive number [kg/m^3], got {self.density!r}")
        if not isinstance(self.see_magnets, bool):
            raise InputError(f"see_magnets must be True or False, got {self.see_magnets!r}")

    def attempt_budget(self, scenario_max_attempts: int) -> int:
        """Physical attempts allowed: ``max_attempts``, else the scenario's, times
        :data:`UNKNOWN_ATTEMPTS_FACTOR` with unknown attachments (one attempt per place tried)."""
        return self.max_attempts or scenario_max_attempts * (
            UNKNOWN_ATTEMPTS_FACTOR if self.attachments == "unknown" else 1
        )


def check_robot_supported(spec, robot: str) -> None:
    """Refuse a robot whose builds of the scenario's task are known not to work (the task says why)."""
    from ..control.controller import available_robots
    from ..errors import NotSupportedError
    from ..tasks import get_task

    unsupported = dict(get_task(spec.task).unsupported_robots)
    if robot in unsupported:
        others = [r for r in available_robots() if r not in unsupported]
        raise NotSupportedError(
            f"scenario {spec.name!r} (task {spec.task!r}) is not supported with the {robot}: {unsupported[robot]}; "
            f"robots it builds with: {', '.join(others)}"
        )
