"""Child process for the kill-and-restart test: anchors models in a loop until it is killed.

Usage: python -m tests.observer_agent.store_writer STORE_PATH. After each model is durably
stored it prints ``stored <n>`` (flushed), so the parent knows what must survive a SIGKILL.
"""

import sys

import numpy as np

from agents.observer.anchor_model import ModelPayload
from agents.observer.anchor_store import AnchorStore


def main(path: str) -> None:
    store = AnchorStore.open(path, "observer")
    rng = np.random.default_rng(7)
    n = sum(len(store.models(s)) for s in store.symbols())
    while True:
        histogram = rng.random((16, 16))
        store.add(f"sym-{n % 5}", ModelPayload({"histogram": histogram / histogram.sum()}, {"n": n}), "gesturer", n)
        if n % 3 == 0:
            store.record_match(f"sym-{n % 5}", None, n)
        n += 1
        print(f"stored {n}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1])
