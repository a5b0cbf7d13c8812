"""`anchoring validate FILE`: every message against the JSON Schema embedded in the file.

Like `mcap validate`, but for content: uses the jsonschema library (Draft 2020-12), not the
project's models, so it checks the file as a third party would read it.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field

from jsonschema import Draft202012Validator

from recordings.reader import Recording


@dataclass
class ValidationReport:
    checked: int = 0
    failures: Counter = field(default_factory=Counter)
    undecodable: Counter = field(default_factory=Counter)
    examples: dict[str, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.failures


def validate_recording(recording: Recording) -> ValidationReport:
    validators = {name: Draft202012Validator(json.loads(data)) for name, data in recording.schemas.items()}
    report = ValidationReport()
    for message in recording.messages:
        if message.undecodable:
            report.undecodable[message.key] += 1  # recorded raw on purpose, flagged: not a failure
            continue
        report.checked += 1
        validator = validators.get(message.schema_name)
        try:
            document = json.loads(message.data)
            error = next(iter(validator.iter_errors(document)), None) if validator else "no schema in the file"
        except ValueError as parse_error:
            error = f"not JSON: {parse_error}"
        if error is not None:
            report.failures[message.key] += 1
            report.examples.setdefault(message.key, str(getattr(error, "message", error))[:200])
    return report
