"""The bringup's DDS rule and how it judges a process's end (no ROS)."""

from __future__ import annotations

import signal
from dataclasses import replace

import pytest

from b2p2_core.bringup.dds import (
    DERIVED_DOMAINS,
    DomainBusy,
    claim_domain,
    dds_scope,
    derived_domain_id,
    parse_domain_id,
)
from b2p2_core.bringup.supervisor import ProcessEnd, signal_name
from b2p2_core.bringup.system import HOSTS, system_from_mapping

BOTH = list(HOSTS)


def _scope(mode: str, hosts=BOTH, environ=None, **kw):
    return dds_scope(mode, hosts, HOSTS, environ if environ is not None else {}, "alice", **kw)


@pytest.mark.parametrize("mode, hosts, expected", [
    ("sim", BOTH, "LOCALHOST"),
    ("teleop", BOTH, "LOCALHOST"),
    ("hardware", BOTH, "SUBNET"),
    ("sim", ["robot"], "SUBNET"),
    ("teleop", ["operator"], "SUBNET"),
    ("hardware", ["robot"], "SUBNET"),
])
def test_discovery_range_follows_mode_and_hosts(mode, hosts, expected):
    scope = _scope(mode, hosts)
    assert scope.discovery_range == expected
    assert scope.open_network == (expected == "SUBNET")
    line = scope.network_line()
    assert bool(line) == scope.open_network
    if line:
        assert f"on domain {scope.domain_id}" in line and f"--domain-id {scope.domain_id}" in line
    if hosts != BOTH and mode != "hardware":
        assert f"--hosts {hosts[0]} alone" in scope.range_reason


def test_subnet_modes_come_from_the_system_file():
    assert _scope("teleop", subnet_modes=("teleop",)).discovery_range == "SUBNET"
    assert _scope("hardware", subnet_modes=()).discovery_range == "LOCALHOST"
    assert system_from_mapping({"modes": ["sim", "hardware"]}).subnet_modes == ("hardware",)
    assert system_from_mapping({"modes": ["sim"]}).subnet_modes == ()
    assert system_from_mapping({"modes": ["sim", "x"], "subnet_modes": ["x"]}).subnet_modes == ("x",)
    assert system_from_mapping({"modes": ["sim", "hardware"], "subnet_modes": []}).subnet_modes == ()
    with pytest.raises(ValueError, match="subnet_modes names unknown modes"):
        system_from_mapping({"modes": ["sim"], "subnet_modes": ["hardware"]})


def test_domain_precedence_option_then_environment_then_login():
    derived = derived_domain_id("alice")
    assert _scope("sim").domain_id == derived and "login 'alice'" in _scope("sim").domain_from
    assert _scope("sim", environ={"ROS_DOMAIN_ID": " 17 "}).domain_id == 17
    assert _scope("sim", environ={"ROS_DOMAIN_ID": ""}).domain_id == derived  # empty: not set
    chosen = _scope("sim", environ={"ROS_DOMAIN_ID": "17"}, domain_id=0)
    assert chosen.domain_id == 0 and chosen.domain_from == "--domain-id"
    assert _scope("sim", domain_id="230").domain_id == 230


def test_a_domain_running_our_nodes_is_never_joined():
    """A second system of the same user (or a leftover of a killed run) holds the derived
    domain: the run moves to the next derived domain free of our nodes and says so; other
    nodes (the operator's teleop on another host, a user's own tools) do not count; an
    explicit domain that is busy is refused, never shared."""
    ours = {"b2p2_sim", "motor_driver", "tension_servo"}
    lo, hi = DERIVED_DOMAINS
    seen = {hi: {"motor_driver", "rviz"}, lo: {"b2p2_sim"}, lo + 1: {"teleop", "joy_driver"}}
    asked: list[int] = []

    def nodes_in(domain: int) -> set[str]:
        asked.append(domain)
        return seen.get(domain, set())

    derived = _scope("sim")
    busy = replace(derived, domain_id=hi)
    scope, said = claim_domain(busy, ours, nodes_in)
    assert asked == [hi, lo, lo + 1] and scope.domain_id == lo + 1   # wraps, skips the busy one
    assert "101 already runs motor_driver" in said and "uses domain 2" in said and "rviz" not in said
    assert "busy" in scope.domain_from and scope.discovery_range == busy.discovery_range

    assert claim_domain(derived, ours, lambda d: {"teleop"}) == (derived, "")   # not ours: joined
    explicit = _scope("sim", domain_id=42)
    with pytest.raises(DomainBusy, match="domain 42 already runs motor_driver.*another --domain-id"):
        claim_domain(explicit, ours, lambda d: {"motor_driver"})
    with pytest.raises(DomainBusy, match="next 3 derived domains are busy"):
        claim_domain(derived, ours, lambda d: {"tension_servo"}, tries=3)


@pytest.mark.parametrize("bad", ["x", "-1", "233", "1.5"])
def test_bad_domain_ids_are_refused(bad):
    with pytest.raises(ValueError, match="ROS_DOMAIN_ID"):
        _scope("sim", environ={"ROS_DOMAIN_ID": bad})
    with pytest.raises(ValueError, match="--domain-id"):
        _scope("sim", domain_id=bad)
    assert parse_domain_id("232", "x") == 232


def test_derived_domains_are_stable_spread_and_never_zero():
    lo, hi = DERIVED_DOMAINS
    names = [f"user{i}" for i in range(3000)] + ["root", "b2p2", "ubuntu", ""]
    ids = [derived_domain_id(n) for n in names]
    assert all(lo <= i <= hi for i in ids) and (lo, hi) == (1, 101)
    assert len(set(ids)) == hi - lo + 1  # every domain of the range is used
    counts = [ids.count(i) for i in range(lo, hi + 1)]
    assert max(counts) < 2 * len(names) / (hi - lo + 1)  # no domain is a crowd
    assert derived_domain_id("alice") == derived_domain_id("alice") != derived_domain_id("bob")


def test_explicit_range_wins_and_environment_values_are_replaced_with_a_note():
    env = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_LOCALHOST_ONLY": "1", "ROS_STATIC_PEERS": "10.0.0.2;robot",
           "ROS_DOMAIN_ID": "5", "PATH": "/bin"}
    scope = _scope("sim", environ=env)
    assert scope.discovery_range == "LOCALHOST"
    assert any("ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET of the environment replaced by LOCALHOST" in n for n in scope.notes)
    assert any("ROS_LOCALHOST_ONLY=1 of the environment removed" in n for n in scope.notes)
    child = scope.environment(env)
    assert "ROS_LOCALHOST_ONLY" not in child
    assert child["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST" and child["ROS_DOMAIN_ID"] == "5"
    assert child["ROS_STATIC_PEERS"] == "10.0.0.2;robot" and child["PATH"] == "/bin"
    assert "static peers 10.0.0.2;robot" in scope.summary()
    kept = _scope("sim", environ=env, discovery_range="subnet")
    assert kept.discovery_range == "SUBNET" and kept.range_reason == "--discovery-range SUBNET"
    assert not any("replaced" in n for n in kept.notes)
    assert _scope("hardware", discovery_range="OFF").discovery_range == "OFF"
    with pytest.raises(ValueError, match="discovery range 'NEAR'"):
        _scope("sim", discovery_range="NEAR")
    assert _scope("sim", environ={"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}).notes == ()


def test_process_ends():
    assert not ProcessEnd("a", 0).failed and ProcessEnd("a", 0).label() == "0" and ProcessEnd("a", 0).problem() == ""
    assert not ProcessEnd("a", 3).failed and ProcessEnd("a", 3).label() == "3"  # its own code: not a signal
    segv = ProcessEnd("b2p2_sim", -signal.SIGSEGV)
    assert segv.failed and segv.label() == "-11 (SIGSEGV)" and segv.problem() == "b2p2_sim died from SIGSEGV (-11)"
    killed = ProcessEnd("x", -signal.SIGKILL, forced=signal.SIGKILL)
    assert killed.failed and killed.problem() == "x did not stop on SIGINT, killed (SIGKILL)"
    termed_clean = ProcessEnd("y", 0, forced=signal.SIGTERM)  # ignored SIGINT, exited on SIGTERM
    assert termed_clean.failed and "did not stop on SIGINT, killed (SIGTERM; exit 0)" in termed_clean.problem()
    stuck = ProcessEnd("z", None, forced=signal.SIGKILL)
    assert stuck.failed and stuck.label() == "running"
    assert stuck.problem() == "z did not stop on SIGINT, still running after SIGKILL"
    assert signal_name(99) == "signal 99" and signal_name(2) == "SIGINT"
