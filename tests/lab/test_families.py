"""Every family's generator output loads, is plausible and is deterministic, over many seeds."""

import math
import subprocess
import sys

import pytest
import yaml

from lab.families.catalog import KNOWN_OBJECTS
from lab.families.families import FAMILIES
from lab.families.generate import UnknownFamily, generate_yaml
from lab.families.plausible import plausibility_problem
from world_sim.scenario import parse_scenario

SEEDS = range(30)


def _load(text: str):
    return parse_scenario(yaml.safe_load(text), "generated")


@pytest.mark.parametrize("family", list(FAMILIES))
def test_every_draw_loads_is_plausible_and_uses_known_targets(family):
    for seed in SEEDS:
        scenario = _load(generate_yaml(family, seed))
        assert scenario.name == f"{family}-{seed}" and scenario.seed == seed
        assert plausibility_problem(scenario) is None
        for obj in scenario.objects:
            if obj.symbol in KNOWN_OBJECTS:  # a known kind is exactly the demo's object
                kind = KNOWN_OBJECTS[obj.symbol]
                assert (obj.shape, obj.mesh, tuple(obj.size_m), tuple(obj.color_rgba)) == (
                    kind.shape,
                    kind.mesh,
                    kind.size_m,
                    kind.color_rgba,
                )
        picks = [t.symbol for t in scenario.tasks if t.action == "pick_up"]
        assert picks and all(symbol in KNOWN_OBJECTS for symbol in picks)
        assert set(scenario.gesturer.known_symbols) == set(KNOWN_OBJECTS)


@pytest.mark.parametrize("family", list(FAMILIES))
def test_the_same_family_and_seed_give_the_same_bytes(family):
    texts = {seed: generate_yaml(family, seed) for seed in range(5)}
    assert all(generate_yaml(family, seed) == text for seed, text in texts.items())
    assert len(set(texts.values())) == len(texts)  # and different seeds differ


def test_the_families_do_what_their_names_say():
    for seed in range(10):
        room = _load(generate_yaml("open-room", seed)).workspace
        assert 3.0 <= room.x_max_m - room.x_min_m <= 10.0 and 3.0 <= room.y_max_m - room.y_min_m <= 10.0
        heap = _load(generate_yaml("clutter", seed)).objects
        assert 5 <= len(heap) <= 8
        assert max(math.dist((a.pose.x_m, a.pose.y_m), (b.pose.x_m, b.pose.y_m)) for a in heap for b in heap) <= 1.2
        near = _load(generate_yaml("near-target", seed))
        target = near.object_by_symbol(near.tasks[0].symbol)
        assert math.dist((near.gesturer.start.x_m, near.gesturer.start.y_m), (target.pose.x_m, target.pose.y_m)) < 0.6
        occluded = _load(generate_yaml("occluders", seed))
        assert any(o.symbol not in KNOWN_OBJECTS for o in occluded.objects)
        similar = _load(generate_yaml("similar-colour", seed))
        wanted = similar.object_by_symbol(similar.tasks[0].symbol).color_rgba
        alike = [o for o in similar.objects if o.symbol.startswith("look-alike")]
        assert len(alike) >= 2 and all(max(abs(a - b) for a, b in zip(o.color_rgba, wanted)) <= 0.0605 for o in alike)
        far = _load(generate_yaml("far-facing-away", seed))
        for robot in (far.gesturer.start, far.observer.start):
            assert min(math.dist((robot.x_m, robot.y_m), (o.pose.x_m, o.pose.y_m)) for o in far.objects) > 1.2
        multi = _load(generate_yaml("multi-task", seed))
        picks = [t.symbol for t in multi.tasks if t.action == "pick_up"]
        assert 3 <= len(picks) <= 5 and len(set(picks)) == len(picks)


def test_an_unknown_family_is_refused():
    with pytest.raises(UnknownFamily, match="known: demo-like"):
        generate_yaml("no-such-family", 1)


def test_cli_generates_to_a_file_and_lists_families(tmp_path):
    out = tmp_path / "s.yaml"
    run = lambda *args: subprocess.run(
        [sys.executable, "-m", "anchoring.cli", "scenarios", *args], capture_output=True, text=True, timeout=60
    )
    done = run("generate", "--family", "clutter", "--seed", "3", "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert out.read_text() == generate_yaml("clutter", 3)
    listed = run("families")
    assert listed.returncode == 0 and [line.split()[0] for line in listed.stdout.splitlines()] == list(FAMILIES)
    bad = run("generate", "--family", "nope", "--seed", "1")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
