"""The committed JSON Schemas are exactly what the code exports: a wire change is a visible diff."""

import json

from protocol.messages import MESSAGE_MODELS
from protocol.schemas import COMMITTED_SCHEMA_DIR, diff_schemas, export_schemas


def test_committed_schemas_match_the_code():
    problems = diff_schemas(COMMITTED_SCHEMA_DIR)
    assert not problems, "run `anchoring schemas export protocol/schemas`:\n" + "\n".join(problems)


def test_export_then_check_round_trip(tmp_path):
    written = export_schemas(tmp_path)
    assert len(written) == len(MESSAGE_MODELS)
    assert diff_schemas(tmp_path) == []
    (tmp_path / "anchoring.ShowRequest.json").write_text("{}")
    (tmp_path / "anchoring.Stale.json").write_text("{}")
    problems = diff_schemas(tmp_path)
    assert any("differs" in p and "ShowRequest" in p for p in problems)
    assert any("not in the code" in p and "Stale" in p for p in problems)


def test_schemas_forbid_extra_fields_and_name_themselves():
    for path in COMMITTED_SCHEMA_DIR.glob("*.json"):
        schema = json.loads(path.read_text())
        assert schema["$id"] == path.stem
        assert schema.get("additionalProperties") is False, path.name


def test_protocol_doc_reference_is_current_and_covers_every_message():
    from pathlib import Path

    from protocol.schemas import REFERENCE_BEGIN, REFERENCE_END, message_reference_markdown

    doc = (Path(__file__).resolve().parents[2] / "docs" / "protocol.md").read_text(encoding="utf-8")
    block = doc[doc.index(REFERENCE_BEGIN) : doc.index(REFERENCE_END) + len(REFERENCE_END)] + "\n"
    assert block == message_reference_markdown(), "run `anchoring schemas reference --write docs/protocol.md`"
    for name in MESSAGE_MODELS:
        assert f"### `{name}`" in doc, name


def test_protocol_doc_statements_are_unique():
    import re
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "protocol.md").read_text(encoding="utf-8")
    statements = re.findall(r"^- \*\*(P-\d+\.\d+)\*\*", doc, flags=re.M)
    assert len(statements) == len(set(statements)) > 40
