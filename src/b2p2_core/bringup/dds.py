"""Which DDS domain and discovery range the system's processes get (no ROS imports).

The rule, shared by the bringup executable and the launch file:

* Discovery range (``ROS_AUTOMATIC_DISCOVERY_RANGE``, ROS 2 Jazzy): ``LOCALHOST`` when every
  host of the system runs on this machine in a mode that is not a network mode (sim and
  teleop with ``--hosts both``); ``SUBNET`` in a network mode (the system file's
  ``subnet_modes``, default: hardware) and whenever one host alone is started (``--hosts
  robot`` or ``--hosts operator``: the other host is another machine). An explicit range
  (``--discovery-range``) wins over the rule. The environment's own range and the
  deprecated ``ROS_LOCALHOST_ONLY`` (which Jazzy still honours and which would override the
  range) are replaced, with a note. ``ROS_STATIC_PEERS`` passes through unchanged.
* Domain (``ROS_DOMAIN_ID``): ``--domain-id`` first, then a ``ROS_DOMAIN_ID`` already set in
  the environment, then one derived from the login name: 1 + CRC-32(name) mod 101, in the
  range 1-101 that is safe on every platform and never 0, the domain everyone shares by
  default. The same user gets the same domain on every host; two users share one by
  accident with a probability of 1/101 per pair.
* A domain where a node of this system already runs (a second ``./b2p2 sim`` of the same
  user, a leftover of a killed run) is never joined: see :func:`claim_domain`.
"""

from __future__ import annotations

import os
import pwd
import zlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace

DISCOVERY_RANGES = ("LOCALHOST", "SUBNET", "OFF", "SYSTEM_DEFAULT")
DOMAIN_ID_MAX = 232          # the largest domain whose DDS ports fit (RTPS port mapping)
DERIVED_DOMAINS = (1, 101)   # inclusive range of derived domains: safe on every platform
DDS_VARIABLES = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS")


@dataclass(frozen=True)
class DdsScope:
    """The DDS settings of one run and why they were chosen."""

    domain_id: int
    domain_from: str        # "--domain-id", "ROS_DOMAIN_ID of the environment", "login 'alice'"
    discovery_range: str    # one of DISCOVERY_RANGES
    range_reason: str       # e.g. "sim mode, every host on this one", "hardware mode"
    static_peers: str = ""  # ROS_STATIC_PEERS passed through (';'-separated), '' if none
    notes: tuple[str, ...] = ()  # environment values replaced or removed

    @property
    def open_network(self) -> bool:
        """Does discovery reach beyond this machine by the range itself?"""
        return self.discovery_range == "SUBNET"

    def variables(self) -> dict[str, str]:
        """The variables every process of the run gets (added to its environment)."""
        return {"ROS_DOMAIN_ID": str(self.domain_id), "ROS_AUTOMATIC_DISCOVERY_RANGE": self.discovery_range}

    def environment(self, base: Mapping[str, str]) -> dict[str, str]:
        """``base`` with the run's DDS variables, without ROS_LOCALHOST_ONLY."""
        env = {k: v for k, v in base.items() if k != "ROS_LOCALHOST_ONLY"}
        env.update(self.variables())
        return env

    def summary(self) -> str:
        """E.g. ``DDS domain 42 (login 'alice'), discovery LOCALHOST (sim mode, every host on this one)``."""
        peers = f", static peers {self.static_peers}" if self.static_peers else ""
        return (f"DDS domain {self.domain_id} ({self.domain_from}), "
                f"discovery {self.discovery_range} ({self.range_reason}){peers}")

    def network_line(self) -> str:
        """The one line said when discovery is open to the subnet ('' otherwise)."""
        if not self.open_network:
            return ""
        return (f"DDS discovery open to the subnet ({self.range_reason}) on domain {self.domain_id} "
                f"({self.domain_from}): every host of this system must use domain {self.domain_id} "
                f"(--domain-id {self.domain_id} or ROS_DOMAIN_ID={self.domain_id})")


def derived_domain_id(login: str) -> int:
    """The default domain of a user: 1 + CRC-32(login) mod 101, in 1..101."""
    lo, hi = DERIVED_DOMAINS
    return lo + zlib.crc32(login.encode("utf-8")) % (hi - lo + 1)


def login_name() -> str:
    """This process's user name (from the password database; the uid if it has none)."""
    try:
        return pwd.getpwuid(os.getuid()).pw_name
    except (ImportError, KeyError):
        return str(os.getuid())


def parse_domain_id(text: str | int, what: str) -> int:
    """A domain id in 0..DOMAIN_ID_MAX; ValueError naming ``what`` otherwise."""
    try:
        value = int(str(text).strip())
    except ValueError:
        raise ValueError(f"{what}: {text!r} is not a DDS domain id (an integer 0-{DOMAIN_ID_MAX})") from None
    if not 0 <= value <= DOMAIN_ID_MAX:
        raise ValueError(f"{what}: domain id {value} outside 0-{DOMAIN_ID_MAX}")
    return value


def parse_discovery_range(text: str) -> str:
    """``localhost`` / ``SUBNET`` / ... -> the Jazzy spelling; ValueError otherwise."""
    value = str(text).strip().upper()
    if value not in DISCOVERY_RANGES:
        raise ValueError(f"discovery range {text!r}: one of {', '.join(DISCOVERY_RANGES)}")
    return value


def _domain(environ: Mapping[str, str], login: str, domain_id: int | str | None) -> tuple[int, str]:
    if domain_id is not None:
        return parse_domain_id(domain_id, "--domain-id"), "--domain-id"
    ambient = environ.get("ROS_DOMAIN_ID", "").strip()
    if ambient:
        return parse_domain_id(ambient, "ROS_DOMAIN_ID"), "ROS_DOMAIN_ID of the environment"
    return derived_domain_id(login), f"derived from login {login!r}"


def _range(mode: str, hosts: Sequence[str], all_hosts: Sequence[str], subnet_modes: Sequence[str],
           discovery_range: str | None) -> tuple[str, str]:
    if discovery_range:
        chosen = parse_discovery_range(discovery_range)
        return chosen, f"--discovery-range {chosen}"
    if mode in subnet_modes:
        return "SUBNET", f"{mode} mode"
    missing = [h for h in all_hosts if h not in hosts]
    if missing:
        return "SUBNET", f"--hosts {','.join(hosts)} alone: {', '.join(missing)} on another machine"
    return "LOCALHOST", f"{mode} mode, every host on this one"


def _notes(environ: Mapping[str, str], discovery_range: str) -> tuple[str, ...]:
    notes = []
    ambient = environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip()
    if ambient and ambient != discovery_range:
        notes.append(f"ROS_AUTOMATIC_DISCOVERY_RANGE={ambient} of the environment replaced by {discovery_range} "
                     f"(--discovery-range {ambient} keeps it)")
    if "ROS_LOCALHOST_ONLY" in environ:
        notes.append(f"ROS_LOCALHOST_ONLY={environ['ROS_LOCALHOST_ONLY']} of the environment removed "
                     f"(deprecated in Jazzy, it would override ROS_AUTOMATIC_DISCOVERY_RANGE={discovery_range})")
    return tuple(notes)


def dds_scope(mode: str, hosts: Sequence[str], all_hosts: Sequence[str], environ: Mapping[str, str], login: str,
              subnet_modes: Sequence[str] = ("hardware",), domain_id: int | str | None = None,
              discovery_range: str | None = None) -> DdsScope:
    """The DDS settings of a run of ``mode`` on ``hosts`` (of ``all_hosts``); see the module doc.

    ``domain_id`` / ``discovery_range``: the explicit overrides (None: not given);
    ``environ``: the environment the bringup was started in; ``login``: the user's name.
    ValueError for a bad domain id or range.
    """
    domain, domain_from = _domain(environ, login, domain_id)
    chosen, reason = _range(mode, hosts, all_hosts, subnet_modes, discovery_range)
    return DdsScope(domain_id=domain, domain_from=domain_from, discovery_range=chosen, range_reason=reason,
                    static_peers=environ.get("ROS_STATIC_PEERS", "").strip(), notes=_notes(environ, chosen))


class DomainBusy(ValueError):
    """The chosen domain already runs nodes of the names this system starts."""


def claim_domain(scope: DdsScope, ours: Iterable[str], nodes_in: Callable[[int], set[str]],
                 tries: int = 8) -> tuple[DdsScope, str]:
    """The scope to run with, and what to say about it ('' if nothing).

    ``nodes_in(domain)`` lists the nodes seen in a domain (the bringup asks DDS). Two systems
    in one domain talk to each other's nodes (two motor drivers on one joint_states, two
    simulators on one /clock), so a domain where a node of ours already runs is not used: an
    explicit domain (--domain-id, ROS_DOMAIN_ID) raises DomainBusy, a derived one moves on to
    the next derived domain that has none of them (up to ``tries``).
    """
    ours = set(ours)
    taken = sorted(ours & nodes_in(scope.domain_id))
    if not taken:
        return scope, ""
    what = f"DDS domain {scope.domain_id} already runs {', '.join(taken)} (another B2P2 system)"
    if not scope.domain_from.startswith("derived"):
        raise DomainBusy(f"{what}: stop it, or give this one another --domain-id")
    lo, hi = DERIVED_DOMAINS
    domain = scope.domain_id
    for _ in range(tries):
        domain = lo + (domain - lo + 1) % (hi - lo + 1)
        if not ours & nodes_in(domain):
            moved = replace(scope, domain_id=domain, domain_from=f"{scope.domain_from}, {scope.domain_id} busy")
            return moved, f"{what}: this one uses domain {domain} (--domain-id {domain} reaches it)"
    raise DomainBusy(f"{what}, and the next {tries} derived domains are busy too: give a free --domain-id")
