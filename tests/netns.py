"""Two test hosts on this machine: network namespaces joined by a veth pair.

Addresses come from 198.18.0.0/24 (RFC 2544's benchmarking range), only ever assigned
inside namespaces this test run creates; multicast is routed on the veth link so DDS
discovery works between the hosts exactly as it would between two machines.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass


@dataclass(frozen=True)
class Host:
    name: str       # namespace name
    address: str    # IPv4 on the shared link

    def argv(self, cmd: list[str]) -> list[str]:
        """``cmd`` run inside this host's namespace."""
        return ["ip", "netns", "exec", self.name, *cmd]


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True, timeout=20)


def netns_available() -> str:
    """'' if namespaces can be made here, else the reason."""
    if shutil.which("ip") is None:
        return "iproute2 (ip) not installed"
    if os.geteuid() != 0:
        return "network namespaces need root"
    probe = f"b2p2probe{os.getpid()}"
    r = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    if r.returncode != 0:
        return f"ip netns add failed: {r.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return ""


@contextmanager
def two_hosts(tag: str = "") -> Iterator[tuple[Host, Host]]:
    """(operator, robot) hosts; removed on exit, with every process still inside them."""
    suffix = f"{os.getpid() % 100000}{tag}"
    a, b = Host(f"b2p2op{suffix}", "198.18.0.1"), Host(f"b2p2rb{suffix}", "198.18.0.2")
    va, vb = f"b2p2a{suffix}"[:15], f"b2p2b{suffix}"[:15]
    try:
        _ip("netns", "add", a.name)
        _ip("netns", "add", b.name)
        _ip("link", "add", va, "type", "veth", "peer", "name", vb)
        _ip("link", "set", va, "netns", a.name)
        _ip("link", "set", vb, "netns", b.name)
        for host, dev in ((a, va), (b, vb)):
            _ip("-n", host.name, "addr", "add", f"{host.address}/24", "dev", dev)
            _ip("-n", host.name, "link", "set", "lo", "up")
            _ip("-n", host.name, "link", "set", dev, "up", "multicast", "on")
            _ip("-n", host.name, "route", "add", "224.0.0.0/4", "dev", dev)
        yield a, b
    finally:
        for host in (a, b):
            pids = subprocess.run(["ip", "netns", "pids", host.name], capture_output=True, text=True).stdout.split()
            for pid in pids:
                try:
                    os.kill(int(pid), 9)
                except (ProcessLookupError, ValueError):
                    pass
            subprocess.run(["ip", "netns", "del", host.name], capture_output=True)
