"""The report of one run: ``index.json`` (implementation -> case -> verdict, duration,
statements, reason, transcript) and ``index.md``, a page to read. Pure (files only)."""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from conformance.verdicts import CaseResult, Verdict


@dataclass
class Report:
    implementation: str
    role: str
    agent_id: str
    results: list[CaseResult] = field(default_factory=list)
    excluded: dict[str, str] = field(default_factory=dict)  # case id -> why it was not run
    notes: list[str] = field(default_factory=list)

    @property
    def failed(self) -> list[CaseResult]:
        return [r for r in self.results if r.verdict is Verdict.FAILED]

    def verdicts(self) -> dict[str, str]:
        return {r.case_id: r.verdict.value for r in self.results}

    def counts(self) -> dict[str, int]:
        counted = Counter(r.verdict.value for r in self.results)
        return {v.value: counted.get(v.value, 0) for v in Verdict}

    def as_dict(self) -> dict[str, Any]:
        return {
            "implementations": {
                self.implementation: {
                    "role": self.role,
                    "agent_id": self.agent_id,
                    "cases": {r.case_id: r.as_dict() for r in self.results},
                    "excluded": dict(self.excluded),
                    "counts": self.counts(),
                    "notes": list(self.notes),
                }
            }
        }

    def write(self, directory: Path) -> tuple[Path, Path]:
        """Write index.json and index.md into ``directory`` (merging other implementations'
        entries already in index.json, so one directory can hold several runs)."""
        directory.mkdir(parents=True, exist_ok=True)
        index = directory / "index.json"
        document: dict[str, Any] = {"implementations": {}}
        if index.is_file():
            try:
                old = json.loads(index.read_text(encoding="utf-8"))
                if isinstance(old.get("implementations"), dict):
                    document = old
            except ValueError:
                pass
        document["implementations"].update(self.as_dict()["implementations"])
        index.write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
        page = directory / "index.md"
        page.write_text(render_markdown(document), encoding="utf-8")
        return index, page


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def render_markdown(document: dict[str, Any]) -> str:
    lines = [
        "# Anchoring protocol conformance report",
        "",
        "Verdicts: OK, NON-STRICT (a SHOULD not met), INFORMATIONAL, UNIMPLEMENTED (optional feature "
        "absent), FAILED (a MUST broken). Statements refer to docs/protocol.md.",
        "",
    ]
    for name, impl in document["implementations"].items():
        counts = ", ".join(f"{k} {v}" for k, v in impl["counts"].items() if v)
        lines += [
            f"## {name} ({impl['role']}, agent id `{impl['agent_id']}`)",
            "",
            f"Totals: {counts or 'no cases run'}",
            "",
        ]
        for note in impl.get("notes", []):
            lines.append(f"- {note}")
        lines += ["", "| case | title | statements | verdict | s | reason |", "|---|---|---|---|---|---|"]
        for case_id, result in impl["cases"].items():
            lines.append(
                f"| [{case_id}](#{_anchor(name, case_id)}) | {_cell(result['title'])} | "
                f"{', '.join(result['statements'])} | **{result['verdict']}** | {result['duration_s']:.1f} | "
                f"{_cell(result['reason'])} |"
            )
        if impl["excluded"]:
            lines += ["", "Excluded:", ""]
            lines += [f"- {case_id}: {why}" for case_id, why in impl["excluded"].items()]
        lines.append("")
        for case_id, result in impl["cases"].items():
            lines += [
                f'<a id="{_anchor(name, case_id)}"></a>',
                f"### {name} {case_id}: {result['title']}",
                "",
                f"**{result['verdict']}** ({', '.join(result['statements'])}, {result['duration_s']:.1f} s) "
                f"{result['reason']}",
                "",
                "```",
            ]
            for line in result.get("transcript", []):
                lines.append(f"{line['sim_s']:9.3f} {line['dir']} {line['key']} {line['kind']} {line['text']}")
            lines += ["```", ""]
    return "\n".join(lines) + "\n"


def _anchor(name: str, case_id: str) -> str:
    return f"{name}-{case_id}".replace(".", "-").replace(" ", "-").lower()
