"""The engine build caches are keyed by (studies.specimen.engine_build): the behaviour hash of
the canonical runs is deterministic and sees the contact law; a registered behaviour reports the
string first keyed for it, an unregistered one the binary's own."""
from studies.specimen import engine_build as E
from studies.specimen.procedure import engine_fingerprint


def test_behaviour_hash_is_deterministic_and_sees_the_law():
    b = E.behaviour_hash()
    assert E.behaviour_hash() == b and len(b) == 16
    assert E.behaviour_hash(mu=0.49) != b        # a 2 % change of the sliding friction moves the hash


def test_a_build_that_moves_the_same_keeps_the_registered_string(monkeypatch):
    b = E.behaviour()
    monkeypatch.setattr(E, "known_builds", lambda: {b: "engine_ext 0.0.0 build 0123456789abcdef"})
    assert engine_fingerprint() == "engine_ext 0.0.0 build 0123456789abcdef"
    monkeypatch.setattr(E, "known_builds", lambda: {})
    assert engine_fingerprint() == E.binary_build() and E.binary_build().startswith("engine_ext ")
