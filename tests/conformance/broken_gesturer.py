"""A deliberately broken gesturer, for testing the conformance kit itself: the minimal example
(examples/minimal_gesturer.py) with one fault switched on.

    python tests/conformance/broken_gesturer.py --fault crash-on-malformed|out-of-order|attempt-limit [minimal flags]

- ``crash-on-malformed``: exits on the first link payload it cannot parse (P-7.1 says survive).
- ``out-of-order``: sends PointingDone before GestureStart (P-5.5 orders them).
- ``attempt-limit``: accepts PleasePoint beyond the attempt limit (P-5.7: three per round).
"""

import importlib.util
import os
import sys
from pathlib import Path

FAULTS = ("crash-on-malformed", "out-of-order", "attempt-limit")


def _minimal():
    path = Path(__file__).resolve().parents[2] / "examples" / "minimal_gesturer.py"
    spec = importlib.util.spec_from_file_location("minimal_gesturer", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> None:
    fault = sys.argv[sys.argv.index("--fault") + 1]
    if fault not in FAULTS:
        raise SystemExit(f"--fault: one of {', '.join(FAULTS)}")
    del sys.argv[sys.argv.index("--fault") : sys.argv.index("--fault") + 2]
    minimal = _minimal()

    class Broken(minimal.Gesturer):
        def handle(self, what, item):
            if fault == "crash-on-malformed" and what == "sample" and item[0].endswith(f"/link/{self.me}"):
                try:
                    minimal.parse(item[1], item[2])
                except minimal.Bad:
                    os._exit(3)
            return super().handle(what, item)

        def send(self, to, kind, cid=None, **fields):
            if fault == "out-of-order" and kind == "GestureStart":
                super().send(
                    to, "PointingDone", cid, symbol=fields["symbol"], round=fields["round"], attempt=fields["attempt"]
                )
            return super().send(to, kind, cid, **fields)

    if fault == "attempt-limit":
        minimal.ATTEMPTS = 99
    minimal.Gesturer = Broken
    minimal.main()


if __name__ == "__main__":
    main()
