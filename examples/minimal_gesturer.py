"""A deliberately minimal gesturer, written from docs/protocol.md alone: eclipse-zenoh and json,
nothing of this project. It proves that the spec is enough to take part, and it is what the
conformance kit must pass on what it implements (docs/conformance.md).

It speaks protocol 1.1. It has no camera and no planner: it "prepares" for one simulated
second, says ReadyToPoint with its right arm, and on PleasePoint sends GestureStart, holds for
``HOLD_S`` simulated seconds and sends PointingDone. It does not move in the world (so it needs
neither its RobotDescription nor the PriorMap, P-6.7, P-6.8). Everything the spec says a
gesturer MUST do on the wire it does: lockstep (P-4.x, order kept across keys P-4.11, nothing
before the first Clock P-4.12), info and the minor version (P-3.3, P-8.4), refusals (P-5.2),
duplicates and stale messages (P-5.11), out of order (P-5.12), limits (P-5.7, P-5.8), deadlines
(P-5.10), peer loss (P-5.13), tasks rejected (P-9.4), typed errors (P-2.3, P-7.x, P-8.1). It does
not decode by kind without an encoding (a MAY).

    python examples/minimal_gesturer.py --agent-id gesturer --connect tcp/127.0.0.1:7447 --symbols car,duck
"""

import argparse
import json
import math
import queue
import re
import signal
import threading

import zenoh

HOLD_S, PREPARE_S, ATTEMPTS, ROUNDS, MINOR = 2.0, 1.0, 3, 3, 1
DEADLINES_S = {"please_point": 900.0, "observation_result": 60.0, "after_result": 900.0}
LINK_KINDS = {
    "ShowRequest",
    "ShowReply",
    "ReadyToPoint",
    "PleasePoint",
    "GestureStart",
    "PointingDone",
    "ObservationResult",
    "Replan",
    "ConversationEnd",
    "ProtocolError",
}
FIELDS = {  # required fields and their JSON types, for the messages a gesturer takes (Section 11)
    "ShowRequest": {"symbol": str},
    "PleasePoint": {"round": int, "attempt": int},
    "ObservationResult": {"round": int, "attempt": int, "success": bool},
    "Replan": {"round": int},
    "ConversationEnd": {"symbol": str, "outcome": str},
    "ProtocolError": {"code": str, "detail": str},
}
OPTIONAL = {
    "ObservationResult": {"failure_reason"},
    "Replan": {"reason"},
    "ConversationEnd": {"reason"},
    "ProtocolError": {"field_path", "in_reply_to_schema", "in_reply_to_seq"},
}
HEADER = {"sender": str, "seq": int, "stamp_ns": int}
JUMP_LIMIT_NS = 86_400 * 10**9  # P-4.16: a Clock this far ahead of the last one is refused


def stamp_of(payload: bytes) -> int:
    """``header.stamp_ns`` if readable, else 0 (the message's own checks then reject it)."""
    try:
        stamp = load_json(payload)["header"]["stamp_ns"]
    except (ValueError, KeyError, TypeError):
        return 0
    return stamp if isinstance(stamp, int) else 0


ID = re.compile(r"^[a-z][a-z0-9_\-]{0,63}$")
MAX_BYTES = 16 * 1024 * 1024


class Bad(Exception):
    def __init__(self, code, detail, field_path=""):
        super().__init__(detail)
        self.code, self.detail, self.field_path = code, detail, field_path


def is_type(value, kind):
    return isinstance(value, kind) and not (kind is int and isinstance(value, bool))


def non_finite(value, path=""):
    """The path of the first NaN or infinity in a parsed document, or None (P-2.3)."""
    if isinstance(value, float) and not math.isfinite(value):
        return path or "(root)"
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for name, inner in items:
        found = non_finite(inner, f"{path}[{name}]" if isinstance(name, int) else f"{path}.{name}".lstrip("."))
        if found:
            return found
    return None


def load_json(payload, **options):
    """json.loads, with deep nesting (1000 ``[``: RecursionError, not ValueError) as the ValueError
    of any other bad JSON, so that one bad sample cannot stop this process (P-7.1)."""
    try:
        return json.loads(payload, **options)
    except RecursionError:
        raise ValueError("JSON nested too deeply") from None


def parse(payload, encoding):
    """The message as a dict, or Bad with the P-7.2 code."""
    if len(payload) > MAX_BYTES:
        raise Bad("too_large", f"{len(payload)} bytes")
    try:
        doc = load_json(payload)  # lenient: NaN and Infinity parse, so the header can be read (P-2.3)
    except ValueError as error:
        raise Bad("not_json", str(error)[:200]) from None
    if not isinstance(doc, dict):
        raise Bad("invalid", "not a JSON object")
    header = doc.get("header")
    if (
        isinstance(header, dict)
        and is_type(header.get("protocol_version", 1), int)
        and header.get("protocol_version", 1) != 1
    ):
        raise Bad("unsupported_version", f"protocol version {header['protocol_version']}", "header.protocol_version")
    kind = doc.get("kind")
    named = (
        encoding[len("application/json;anchoring.") :] if encoding.startswith("application/json;anchoring.") else None
    )
    if named is None:
        raise Bad("unknown_schema", f"encoding {encoding!r} names no anchoring schema")
    if named not in LINK_KINDS and named not in ("Clock", "TickAck", "IdleUntil", "PositioningPose", "TaskRequest"):
        raise Bad("unknown_schema", f"no schema {named}")
    if named not in LINK_KINDS:
        raise Bad("wrong_key", f"{named} is not a link message")
    if kind != named:
        raise Bad("invalid", f"kind {kind!r} contradicts the encoding {named}", "kind")
    bad_number = non_finite(doc)
    if bad_number:
        raise Bad("invalid", "numbers must be finite", bad_number)
    if not isinstance(header, dict):
        raise Bad("invalid", "no header", "header")
    for name, kind_type in HEADER.items():
        if not is_type(header.get(name), kind_type):
            raise Bad("invalid", f"header.{name} missing or of the wrong type", "header." + name)
    if set(header) - {"sender", "conversation_id", "seq", "stamp_ns", "protocol_version"}:
        raise Bad("invalid", "unknown header field", "header")
    required = FIELDS.get(kind, {})
    allowed = set(required) | OPTIONAL.get(kind, set()) | {"header", "kind"}
    if kind in FIELDS:
        for name in doc:
            if name not in allowed:
                raise Bad("invalid", f"unknown field {name}", name)
        for name, kind_type in required.items():
            if not is_type(doc.get(name), kind_type):
                raise Bad("invalid", f"{name} missing or of the wrong type", name)
    return doc


class Gesturer:
    def __init__(self, session, root, me, symbols):
        self.session, self.root, self.me, self.symbols = session, root, me, set(symbols)
        self.inbox = queue.Queue()
        self.seq, self.now_ns, self.tick, self.wake_seen, self.epoch = 0, 0, -1, 0, ""
        self.last_seq = {}  # sender -> last seq taken in (P-5.11)
        self.conv = None  # the open conversation (P-5.14): dict
        self.timer_ns = None  # the next thing to do at a simulated time
        self.early = []  # wake samples taken before the first Clock, handled once it comes (P-4.12)
        for key in (f"{root}/link/{me}", f"{root}/world/{me}/state/**", f"{root}/tasks/{me}", f"{root}/world/clock"):
            # a direct callback keeps the arrival order across the subscriptions (P-4.11); it only
            # copies out: zenoh's sample buffers are not ours to keep after it
            session.declare_subscriber(
                key,
                zenoh.handlers.Callback(
                    lambda s: self.inbox.put(
                        ("sample", (str(s.key_expr), s.payload.to_bytes(), str(s.encoding) if s.encoding else ""))
                    ),
                    indirect=False,
                ),
            )
        session.liveliness().declare_subscriber(f"{root}/agents/*", lambda s: self.inbox.put(("presence", s)))
        session.declare_queryable(f"{root}/agents/{me}/info", lambda q: self.inbox.put(("query", q)))
        self.token = session.liveliness().declare_token(f"{root}/agents/{me}")  # after the subscriptions (P-4.4)

    # -- out ------------------------------------------------------------------------------------
    def header(self, cid=""):
        self.seq += 1
        return {
            "sender": self.me,
            "conversation_id": cid,
            "seq": self.seq - 1,
            "stamp_ns": self.now_ns,
            "protocol_version": 1,
        }

    def put(self, key, kind, cid="", **fields):
        present = {name: value for name, value in fields.items() if value is not None}  # P-2.5: never null
        body = json.dumps({"header": self.header(cid), "kind": kind, **present})
        self.session.put(
            key,
            body,
            encoding=zenoh.Encoding(f"application/json;anchoring.{kind}"),
            congestion_control=zenoh.CongestionControl.BLOCK,
        )  # P-1.9: lockstep messages

    def send(self, to, kind, cid=None, **fields):
        self.put(f"{self.root}/link/{to}", kind, self.conv["cid"] if cid is None else cid, **fields)

    def error(self, to, code, detail, field_path="", seq=None, cid=""):
        self.put(
            f"{self.root}/link/{to}",
            "ProtocolError",
            cid,
            code=code,
            detail=detail,
            field_path=field_path,
            in_reply_to_seq=seq,
        )

    def report(self):
        if self.tick < 0:
            return
        self.put(
            f"{self.root}/world/lockstep/{self.me}",
            "IdleUntil",
            tick=self.tick,
            until_ns=self.timer_ns,
            wake_seen=self.wake_seen,
        )

    # -- the dialogue ---------------------------------------------------------------------------
    def on_link(self, msg):
        h, kind = msg["header"], msg["kind"]
        sender, cid = h["sender"], h.get("conversation_id", "")
        if h["seq"] <= self.last_seq.get(sender, -1):
            return  # a copy (P-5.11)
        self.last_seq[sender] = h["seq"]
        if kind == "ProtocolError":
            return  # never answered (P-7.3)
        c = self.conv
        if kind == "ShowRequest":
            if not cid:
                return self.error(
                    sender, "invalid", "a ShowRequest needs a conversation id", "header.conversation_id", h["seq"]
                )
            if c and (c["peer"], c["cid"]) == (sender, cid):
                return self.send(sender, "ShowReply", cid, symbol=c["symbol"], accepted=True)  # repeated (P-5.2)
            reason = "unknown_symbol" if msg["symbol"] not in self.symbols else "busy" if c else None
            if reason:
                return self.send(sender, "ShowReply", cid, symbol=msg["symbol"], accepted=False, reason=reason)
            self.conv = {
                "peer": sender,
                "cid": cid,
                "symbol": msg["symbol"],
                "round": 1,
                "attempt": 0,
                "step": "preparing",
            }
            self.send(sender, "ShowReply", symbol=msg["symbol"], accepted=True)
            self.timer_ns = self.now_ns + int(PREPARE_S * 1e9)
            return
        if not c or (sender, cid) != (c["peer"], c["cid"]):
            return  # another conversation (P-5.11)
        at = (msg.get("round", 0), msg.get("attempt", 0))
        now = (c["round"], c["attempt"])
        if kind == "ConversationEnd":
            self.conv, self.timer_ns = None, None
        elif kind == "PleasePoint" and at <= now:
            return  # stale
        elif kind == "PleasePoint" and c["step"] == "ready" and at[0] == c["round"] and at[1] > ATTEMPTS:
            self.error(sender, "out_of_order", f"attempt {at[1]}: at most {ATTEMPTS} (P-5.7)", "attempt", h["seq"], cid)
        elif (
            kind == "PleasePoint"
            and c["step"] == "ready"
            and at == (c["round"], c["attempt"] + 1)
            and at[1] <= ATTEMPTS
        ):
            c.update(attempt=at[1], step="pointing")
            self.send(
                sender, "GestureStart", symbol=c["symbol"], arm="right", round=at[0], attempt=at[1], hold_s=HOLD_S
            )
            self.timer_ns = self.now_ns + int(HOLD_S * 1e9)
        elif kind == "ObservationResult" and (at < now or (at == now and c.get("result_seen"))):
            return  # stale
        elif kind == "ObservationResult" and c["step"] == "ready" and at == now and c["attempt"] > 0:
            c["result_seen"] = True
            self.timer_ns = self.now_ns + int(DEADLINES_S["after_result"] * 1e9)
        elif kind == "Replan" and msg["round"] <= c["round"]:
            return  # stale
        elif kind == "Replan" and (msg["round"] > ROUNDS or msg["round"] != c["round"] + 1):
            self.error(sender, "out_of_order", f"Replan to round {msg['round']} (P-5.8)", "round", h["seq"], cid)
        elif kind == "Replan" and c["step"] == "ready" and msg["round"] == c["round"] + 1 <= ROUNDS:
            c.update(round=msg["round"], attempt=0, step="preparing", result_seen=False)
            self.timer_ns = self.now_ns + int(PREPARE_S * 1e9)
        else:
            self.error(
                sender,
                "out_of_order",
                f"{kind} while {c['step']} in round {c['round']}, attempt {c['attempt']}",
                "kind",
                h["seq"],
                cid,
            )

    def on_timer(self):
        c, self.timer_ns = self.conv, None
        if c is None:
            return
        if c["step"] == "preparing":
            c.update(step="ready", result_seen=False)
            self.send(c["peer"], "ReadyToPoint", symbol=c["symbol"], arm="right", round=c["round"])
            self.timer_ns = self.now_ns + int(DEADLINES_S["please_point"] * 1e9)
        elif c["step"] == "pointing":
            c["step"] = "ready"
            self.send(c["peer"], "PointingDone", symbol=c["symbol"], round=c["round"], attempt=c["attempt"])
            self.timer_ns = self.now_ns + int(DEADLINES_S["observation_result"] * 1e9)
        else:  # a deadline of P-5.10
            self.send(
                c["peer"],
                "ConversationEnd",
                symbol=c["symbol"],
                outcome="aborted",
                reason=f"no answer in round {c['round']}, attempt {c['attempt']} before the deadline",
            )
            self.conv = None

    # -- the loop -------------------------------------------------------------------------------
    def handle(self, what, item):
        if what == "query":
            payload = item.payload.to_bytes() if item.payload is not None else b""
            try:
                if payload:
                    try:
                        doc = load_json(payload)
                    except ValueError:
                        raise Bad("not_json", "not JSON") from None
                    allowed = {"header", "kind", "protocol_minor"}
                    if not isinstance(doc, dict) or doc.get("kind") != "InfoRequest" or set(doc) - allowed:
                        raise Bad("invalid", "not an InfoRequest")
                kind, body = (
                    "AgentInfo",
                    {
                        "agent_id": self.me,
                        "role": "gesturer",
                        "protocol_version": 1,
                        "supported_versions": [1],
                        "symbols": sorted(self.symbols),
                    },
                )
                if payload and "protocol_minor" in doc:  # announced only to who asks (P-8.4)
                    body["protocol_minor"] = MINOR
            except Bad as bad:
                kind, body = "ProtocolError", {"code": bad.code, "detail": bad.detail}
            item.reply(
                item.key_expr,
                json.dumps({"header": self.header(), "kind": kind, **body}),
                encoding=zenoh.Encoding(f"application/json;anchoring.{kind}"),
            )
            item.drop()
            return False
        if what == "presence":
            lost = str(item.key_expr).rsplit("/", 1)[-1]
            if item.kind == zenoh.SampleKind.DELETE:
                self.last_seq.pop(lost, None)
                if self.conv and self.conv["peer"] == lost:
                    self.conv, self.timer_ns = None, None  # P-5.13: end here, send nothing
            return False
        key, payload, encoding = item
        if key == f"{self.root}/world/clock":
            try:
                clock = load_json(payload)
                tick, now, sender = clock["tick"], clock["sim_time_ns"], clock["header"]["sender"]
                epoch = clock["header"].get("conversation_id", "")
            except (ValueError, KeyError, TypeError, AttributeError):
                return False
            if sender != "world" or (self.tick >= 0 and (epoch != self.epoch or now - self.now_ns > JUMP_LIMIT_NS)):
                return False  # P-4.16: from the world only, no jump, no new epoch (this example never sees a restart)
            self.epoch = epoch
            if tick >= self.tick:
                self.tick, self.now_ns = tick, now
                early, self.early = self.early, []
                for sample in early:  # taken before the first Clock (P-4.12)
                    self.take(*sample)
                if self.timer_ns is not None and now >= self.timer_ns:
                    self.on_timer()
                return True
            return False
        self.wake_seen += 1  # every sample on a wake key counts, malformed ones too (P-4.4)
        if self.tick < 0:
            self.early.append(item)  # no Clock yet: nothing is acted on (P-4.12)
            return False
        return self.take(key, payload, encoding)

    def take(self, key, payload, encoding):
        """One wake sample at the current tick."""
        if key == f"{self.root}/tasks/{self.me}":
            self.on_task(payload, encoding)
            return True
        if key == f"{self.root}/link/{self.me}":
            if stamp_of(payload) > self.now_ns:
                return True  # P-4.15: taken in arrival order, no honest stamp is after the Clock before it
            try:
                self.on_link(parse(payload, encoding))
            except Bad as bad:
                try:
                    header = load_json(payload).get("header", {})
                    sender, seq = header.get("sender"), header.get("seq")
                except (ValueError, AttributeError):
                    sender, seq = None, None
                if (
                    isinstance(sender, str)
                    and ID.match(sender)
                    and '"kind": "ProtocolError"' not in payload.decode("utf-8", "replace")
                ):
                    self.error(
                        sender, bad.code, bad.detail, bad.field_path, seq if is_type(seq, int) and seq >= 0 else None
                    )
        return True

    def on_task(self, payload, encoding):
        """A gesturer takes no tasks (P-9.4): TaskResult(rejected), or ProtocolError if unreadable."""
        result_key = f"{self.root}/tasks/{self.me}/result"
        try:
            task = load_json(payload)
            ok = encoding == "application/json;anchoring.TaskRequest" and isinstance(task, dict)
            task_id, symbol = (task.get("task_id"), task.get("symbol")) if ok else (None, None)
        except ValueError:
            task_id = symbol = None
        if not (isinstance(task_id, str) and isinstance(symbol, str) and ID.match(symbol)):
            return self.put(result_key, "ProtocolError", code="invalid", detail="not a TaskRequest")
        self.put(
            result_key,
            "TaskResult",
            task_id=task_id,
            symbol=symbol,
            outcome="rejected",
            reason="a gesturer takes no tasks",
            used_gesture=False,
            attempts=0,
            rounds=0,
            sim_time_s=0.0,
        )

    def run(self, stop):
        while not stop.is_set():
            try:
                item = self.inbox.get(timeout=0.1)
            except queue.Empty:
                continue
            report = self.handle(*item)
            while True:  # everything that is there now, then one report (P-4.6)
                try:
                    report = self.handle(*self.inbox.get_nowait()) or report
                except queue.Empty:
                    break
            if report:
                self.report()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agent-id", default="gesturer")
    parser.add_argument("--connect", default="tcp/127.0.0.1:7447")
    parser.add_argument("--root", default="anchoring")
    parser.add_argument("--symbols", default="car,duck,mug,teddy,ball,block")
    args = parser.parse_args()
    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([args.connect]))
    config.insert_json5("scouting/multicast/enabled", "false")
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    session = zenoh.open(config)  # opened after the start, never inherited (P-1.7)
    gesturer = Gesturer(session, args.root, args.agent_id, args.symbols.split(","))
    print(f"minimal gesturer {args.agent_id} ready", flush=True)
    gesturer.run(stop)
    gesturer.token.undeclare()
    session.close()


if __name__ == "__main__":
    main()
