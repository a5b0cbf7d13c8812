"""Encode models to bytes plus a Zenoh encoding string; decode bytes back, or one typed error.

The encoding is ``application/json;<schema name>``. ``decode`` never raises anything but
DecodeError, whose ``code`` is one of ProtocolError's codes, so a node can always answer bad
input with a typed ProtocolError (docs/protocol.md, P-7.x).

This is the one place a payload is parsed (P-7.1): its guards are the size limit, the nesting
limit (pydantic's JSON parser stops at 200 levels, Python's ``json`` at its recursion limit,
both turned into ``not_json`` here rather than a RecursionError in the receiver), the models'
refusal of non-finite numbers (``allow_inf_nan=False``) and of anything but an object. What a
receiver needs from an undecodable payload (the sender to answer, the stamp to wait for) comes
with the DecodeError (``header``), read from this same parse, so no receiver parses again.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from functools import cache, lru_cache
from typing import Any, cast

from pydantic import ValidationError

from protocol.messages import FAMILIES, MESSAGE_MODELS, ErrorCode, Family, Message, WireModel
from protocol.version import SUPPORTED_PROTOCOL_VERSIONS

JSON_MIME = "application/json"
MAX_PAYLOAD_BYTES = 16 * 1024 * 1024
"""Largest payload accepted (a 640 x 480 RGB-D frame is well under 2 MiB)."""


class DecodeError(ValueError):
    """Why a payload is not a valid message: ``code``, a human ``detail``, and a field path.

    ``seq`` is the rejected message's ``header.seq`` when its header could be read, so that
    the answer can carry ``in_reply_to_seq`` (P-7.2); None otherwise.
    """

    def __init__(
        self, code: ErrorCode, detail: str, field_path: str = "", schema_name: str = "", seq: int | None = None
    ) -> None:
        super().__init__(f"{code}: {detail}" + (f" (at {field_path})" if field_path else ""))
        self.code: ErrorCode = code
        self.detail = detail
        self.field_path = field_path
        self.schema_name = schema_name
        self.header: dict[str, Any] = {}
        """The payload's ``header`` object as parsed, unvalidated ({} when there is none): what a
        receiver may read from bad input (agents/runtime/payload.py) without parsing it again."""
        self.seq = seq


def encoding_for(model: type[WireModel] | WireModel) -> str:
    return f"{JSON_MIME};{model.SCHEMA_NAME}"


@cache
def _encoding_of_class(model: type[WireModel]) -> str:
    """encoding_for, formatted once per model class: ``encode`` formats no string per message."""
    return encoding_for(model)


def encode(message: WireModel) -> tuple[bytes, str]:
    """The JSON bytes of ``message`` and its Zenoh encoding string.

    A field without a value (None) is left out rather than sent as null (P-2.5): the schemas
    give every field one type, as Foxglove requires, and an optional field is simply absent.
    The model's own serializer gives the bytes ``model_dump_json`` would give as text (that
    decodes them to a str, which would be encoded back here: the bus's hot path, issue 19).
    """
    return message.__pydantic_serializer__.to_json(message, exclude_none=True), _encoding_of_class(type(message))


def schema_name_from_encoding(encoding: str | None) -> str | None:
    """``application/json;anchoring.ShowRequest`` -> ``anchoring.ShowRequest``; else None."""
    if not encoding:
        return None
    mime, _, schema = encoding.partition(";")
    if mime.strip() != JSON_MIME or not schema.strip():
        return None
    return schema.strip()


def _path(loc: tuple[Any, ...]) -> str:
    text = ""
    for part in loc:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


def _json_object(value: Any) -> dict[str, Any] | None:
    """``value`` when it is a parsed JSON object (json.loads gives string keys), else None."""
    return cast("dict[str, Any]", value) if isinstance(value, dict) else None


def _member(value: Any, name: str) -> Any:
    """``value[name]`` when ``value`` is a JSON object holding it, else None."""
    document = _json_object(value)
    return document.get(name) if document is not None else None


def _header_seq(document: Any) -> int | None:
    """``header.seq`` of a parsed document, when it is a valid one (a JSON integer >= 0)."""
    seq = _member(_member(document, "header"), "seq")
    return seq if isinstance(seq, int) and not isinstance(seq, bool) and seq >= 0 else None


def _lone_surrogate_path(value: Any, path: tuple[Any, ...] = ()) -> tuple[Any, ...] | None:
    """Where a string (or an object key) holds a lone UTF-16 surrogate (``"\\ud800"``), which
    Python's JSON parser takes but no UTF-8 text can hold; None if nowhere. Pydantic's own
    parser rejects such a document without saying where, so the field is looked up here."""
    if isinstance(value, str):
        try:
            value.encode("utf-8")
        except UnicodeEncodeError:
            return path
        return None
    items: Iterable[tuple[Any, Any]] = ()
    if isinstance(value, dict):
        items = cast("dict[Any, Any]", value).items()
    elif isinstance(value, list):
        items = enumerate(cast("list[Any]", value))
    for key, item in items:
        found = (_lone_surrogate_path(key, (*path, key)) if isinstance(key, str) else None) or _lone_surrogate_path(
            item, (*path, key)
        )
        if found is not None:
            return found
    return None


def _check_version(document: Any) -> None:
    version = _member(_member(document, "header"), "protocol_version")
    if isinstance(version, int) and not isinstance(version, bool) and version not in SUPPORTED_PROTOCOL_VERSIONS:
        raise DecodeError(
            "unsupported_version",
            f"protocol version {version} not supported (supported: {sorted(SUPPORTED_PROTOCOL_VERSIONS)})",
            "header.protocol_version",
        )


def _model_for(document: Any, encoding: str | None, family: Family | None) -> type[WireModel]:
    schema_name = schema_name_from_encoding(encoding)
    kind = _member(document, "kind")
    if schema_name is None and isinstance(kind, str):
        schema_name = f"anchoring.{kind}"
    if schema_name is None:
        raise DecodeError("unknown_schema", "no schema named: neither a JSON encoding with a schema nor a 'kind'")
    model = MESSAGE_MODELS.get(schema_name)
    if model is None:
        raise DecodeError("unknown_schema", f"unknown schema {schema_name!r}", schema_name=schema_name)
    if family is not None and not family.accepts(model):
        raise DecodeError("wrong_key", f"{schema_name} is not carried on {family.name} keys", schema_name=schema_name)
    if (
        issubclass(model, Message)
        and isinstance(document, dict)
        and kind
        not in (
            None,
            model.SCHEMA_NAME.removeprefix("anchoring."),
        )
    ):
        raise DecodeError("invalid", f"kind {kind!r} contradicts the encoding {schema_name}", "kind")
    return model


@lru_cache(maxsize=4096)
def _fast_model(encoding: str | None, family: str | Family | None) -> type[WireModel] | None:
    """The model an encoding names, if the family may carry it (cached: a node sees few encodings)."""
    model = MESSAGE_MODELS.get(schema_name_from_encoding(encoding) or "")
    if model is None:
        return None
    family_obj = FAMILIES.get(family) if isinstance(family, str) else family
    if family is not None and (family_obj is None or not family_obj.accepts(model)):
        return None
    return model


def decode(
    payload: bytes | bytearray | memoryview, encoding: str | None = None, family: str | Family | None = None
) -> WireModel:
    """Decode one payload. ``family`` (a FAMILIES name) restricts what the key may carry.

    Raises DecodeError and nothing else; its ``header`` is the payload's header object when
    the payload parsed as a JSON object with one.
    """
    document: Any = None
    try:
        data = payload if type(payload) is bytes else bytes(payload)
        if len(data) > MAX_PAYLOAD_BYTES:
            raise DecodeError("too_large", f"{len(data)} bytes, more than {MAX_PAYLOAD_BYTES}")
        # The common case in one parse, inline (the bus's hot path, issue 19): the encoding
        # names a schema the key may carry, and it validates. Anything else falls through to
        # the careful path below, which finds out what exactly is wrong.
        model = _fast_model(encoding, family)
        if model is not None:
            try:
                # what model_validate_json calls, without its Python wrapper
                message: WireModel = model.__pydantic_validator__.validate_json(data, strict=True)
            except ValidationError:
                pass
            else:
                if not isinstance(message, Message) or message.header.protocol_version in SUPPORTED_PROTOCOL_VERSIONS:
                    return message
        try:
            document = json.loads(data)
        except (ValueError, RecursionError) as error:
            raise DecodeError("not_json", f"not JSON: {error}"[:300]) from None
        if not isinstance(document, dict):
            raise DecodeError("invalid", f"a message is a JSON object, not {type(document).__name__}")
        _check_version(document)
        family_obj = FAMILIES.get(family) if isinstance(family, str) else family
        if isinstance(family, str) and family_obj is None:
            raise DecodeError("wrong_key", f"no message family {family!r}")
        model = _model_for(document, encoding, family_obj)
        validator = family_obj.adapter if family_obj and model in family_obj.anchoring_models else None
        try:
            if validator is not None:
                return validator.validate_json(data, strict=True)
            return model.model_validate_json(data, strict=True)
        except ValidationError as error:
            first = error.errors(include_url=False)[0]
            loc = first["loc"]
            if validator is not None and loc and loc[0] == _member(document, "kind"):
                loc = loc[1:]  # the union adapter prefixes the discriminator tag
            count = error.error_count()
            more = f" (and {count - 1} more)" if count > 1 else ""
            detail = f"{model.SCHEMA_NAME}: {first['msg']}{more}"
            if not loc and first["type"] == "json_invalid" and (where := _lone_surrogate_path(document)) is not None:
                loc, detail = where, f"{model.SCHEMA_NAME}: a lone UTF-16 surrogate is not text"
            raise DecodeError("invalid", detail, _path(loc), model.SCHEMA_NAME) from None
    except DecodeError as error:
        error.header = _header_of(document)
        if error.seq is None:
            error.seq = _header_seq(document)
        raise
    except Exception as error:  # noqa: BLE001 - the promise is one error type, whatever the input
        undecodable = DecodeError("invalid", f"undecodable: {type(error).__name__}: {error}"[:300])
        undecodable.header = _header_of(document)
        undecodable.seq = _header_seq(document)
        raise undecodable from None


def _header_of(document: Any) -> dict[str, Any]:
    header = _json_object(_member(document, "header"))
    return header if header is not None else {}
