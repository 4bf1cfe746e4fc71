"""The project's own errors; the CLI maps each to an exit code (DESIGN section 5).

Core functions may raise these (raising is not printing or exiting): `InputError` for data a
user must fix (exit 3), `NotTrustworthy` for a result that was computed but fails a check (exit 4).
Each class has the `label` its one-line message starts with (`hem: LABEL: <where>: <what>`): exit 4
says what failed, "not trustworthy" only for a computation that is not (no convergence, a quality
gate), "failed" for design targets missed, "differ" for two sets that differ.
"""


class HemError(Exception):
    """Base class. `where` names the file, line or key; `hint` says what to do."""

    exit_code = 1
    label = "error"

    def __init__(self, what: str, *, where: str | None = None, hint: str | None = None):
        super().__init__(what)
        self.what = what
        self.where = where
        self.hint = hint

    def __str__(self) -> str:
        return f"{self.where}: {self.what}" if self.where else self.what

    def renamed(self, names: dict[str, str]) -> "HemError":
        """The same error with each text of `names` (a core function's argument names, which the
        core may use) replaced in its message and hint by what the user typed: the CLI maps
        {"min_frequency": "--min-frequency"}."""
        def rename(text):
            for old, new in names.items():
                text = text.replace(old, new) if text else text
            return text

        return type(self)(rename(self.what), where=self.where, hint=rename(self.hint))


class InputError(HemError, ValueError):
    """Bad input: file, column, unit, value or schema (exit 3)."""

    exit_code = 3


class NotTrustworthy(HemError):
    """Computed but not trustworthy: no convergence, a failed quality gate (exit 4)."""

    exit_code = 4
    label = "not trustworthy"


class TargetsMissed(NotTrustworthy):
    """A trustworthy result that misses its design targets (`hem check`, a pipeline's spec): exit 4,
    `hem: failed: ...`."""

    label = "failed"


class Differ(NotTrustworthy):
    """Two inputs compared and found different (`hem params diff`): exit 4, `hem: differ: ...`."""

    label = "differ"
