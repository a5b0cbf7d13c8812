"""The protocol conformance kit (issue 10): numbered cases keyed to docs/protocol.md, a kit
that plays the counterpart of the implementation under test over the wire, and a report.

See docs/conformance.md. The pure parts (verdicts, the case registry, the report) import no
transport; the kit and the cases talk Zenoh through protocol/.
"""
