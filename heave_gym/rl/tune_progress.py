"""A campaign's progress in the driver (imports Ray Tune: the ray extra): one bar of
environment steps over all trials, and a line per finished trial, on stderr.

Tune keeps an experiment's callbacks with it and, when :func:`heave_gym.rl.campaign.run_campaign`
resumes an interrupted campaign, gives back those of the run that started it. So the callback
keeps only the trials' steps; what it shows, and whether, is the running command's
(:meth:`Progress.show`), read at each result.
"""

from __future__ import annotations

import sys
from typing import Any, ClassVar

from ray import tune
from tqdm import tqdm

__all__ = ["Progress"]


class Progress(tune.Callback):
    """Steps per trial (its latest result's ``timesteps``) into the running command's bar."""

    #: the running command's campaign name, total steps and whether the bar shows
    shown: ClassVar[tuple[str, int, bool]] = ("", 0, False)
    #: the bar, in the process that shows it
    bar: ClassVar[Any] = None

    def __init__(self) -> None:
        self.steps: dict[str, int] = {}

    @classmethod
    def show(cls, name: str, total: int, progress: bool) -> None:
        """Set what the bar shows, before the campaign's ``fit``: the campaign's name, its
        environment steps over all trials, and whether it shows (``--no-progress``)."""
        cls.close()
        cls.shown = (name, total, progress)

    @classmethod
    def close(cls) -> None:
        if cls.bar is not None:
            cls.bar.close()
            cls.bar = None

    def on_trial_result(self, iteration: int, trials: list, trial: Any, result: dict,
                        **info: Any) -> None:  # fmt: skip
        name, total, progress = self.shown
        if type(self).bar is None:
            type(self).bar = tqdm(total=total, unit="env-step", unit_scale=True,
                                  desc=f"sweep {name}", disable=not progress, file=sys.stderr)
        self.steps[trial.trial_id] = int(result.get("timesteps", 0))
        self.bar.n = sum(self.steps.values())
        self.bar.refresh()

    def on_trial_complete(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
        """The trial's last result (its held-out error; Tune passes a result that says
        ``done`` here, not to :meth:`on_trial_result`)."""
        result = trial.last_result or {}
        if "heldout_mm" not in result:
            return
        self.on_trial_result(iteration, trials, trial, result)
        self.bar.write(f"trial {trial.trial_id} done: held-out RMS‖e‖ "
                       f"{result['heldout_mm']:.2f} mm (controller alone "
                       f"{result['classical_mm']:.2f} mm)", file=sys.stderr)  # fmt: skip
