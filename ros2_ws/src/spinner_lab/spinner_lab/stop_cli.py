"""``spinner-lab stop``: from any shell, bring every shaker on the ROS domain(s) to zero drive now.

Finds every ``shaker/stop`` service (std_srvs/Trigger, in any namespace unless
``--namespace`` names some) on this shell's ROS domain (``ROS_DOMAIN_ID``, else 0) and
on every domain a live run of this machine has claimed (:mod:`spinner_lab.isolation`),
or on the domains given with ``--domain-id``, and calls each as soon as it is
discovered. The shaker node then ramps its drive to zero over its
``operator_stop_s`` starting with the next DAQ block (zero within 0.2 s of the
request). Prints one line per shaker with the wall time the request was sent; exits
1 when no shaker answered.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ThreadPoolExecutor

import psutil
from spinner_common.verbs import CliError, Verb

from spinner_lab.isolation import DomainClaim, claim_dir, environment_domain

STOP_SERVICE = "shaker/stop"
GRACE_S = 0.3
"""After the first shaker is found, how long to keep looking for more (s)."""


def claimed_domains() -> list[int]:
    """The domains that live runs of this machine hold (their claim files name a running process)."""
    out = []
    for path in sorted(claim_dir().glob("domain-*.lock")):
        domain = path.stem.removeprefix("domain-")
        pid = DomainClaim.holder(int(domain)).split(" ", 1)[0] if domain.isdigit() else ""
        if pid.isdigit() and psutil.pid_exists(int(pid)):
            out.append(int(domain))
    return out


def _matches(name: str, namespaces: list[str]) -> bool:
    if not (name == f"/{STOP_SERVICE}" or name.endswith(f"/{STOP_SERVICE}")):
        return False
    ns = name[: -len(STOP_SERVICE) - 1] or "/"
    return not namespaces or ns in namespaces


def stop_on_domain(domain_id: int, namespaces: list[str], timeout_s: float) -> list[tuple[str, bool, str]]:
    """Call every matching shaker/stop service on one domain; [(service, success, message)]."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import Trigger

    ctx = rclpy.Context()
    rclpy.init(args=[], context=ctx, domain_id=domain_id)
    node = rclpy.create_node("spinner_lab_stop", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    pending: dict[str, object] = {}
    results: list[tuple[str, bool, str]] = []
    deadline = time.monotonic() + timeout_s
    try:
        while time.monotonic() < deadline:
            for name, types in node.get_service_names_and_types():
                if name in pending or "std_srvs/srv/Trigger" not in types or not _matches(name, namespaces):
                    continue
                client = node.create_client(Trigger, name)
                if not client.wait_for_service(timeout_sec=max(0.0, deadline - time.monotonic())):
                    continue
                pending[name] = client.call_async(Trigger.Request())
                print(f"stop: sent to {name} (domain {domain_id}) at {time.time():.6f}", flush=True)
                if len(pending) == 1:
                    deadline = min(deadline, time.monotonic() + GRACE_S)
            executor.spin_once(timeout_sec=0.02)
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and not all(f.done() for f in pending.values()):
            executor.spin_once(timeout_sec=0.02)
        for name, fut in pending.items():
            resp = fut.result() if fut.done() else None
            results.append((name, bool(resp and resp.success), resp.message if resp else "no answer"))
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return results


class StopVerb(Verb):
    """The ``stop`` verb."""

    help = "Stop every shaker now (its drive at zero within 0.2 s): calls shaker/stop on the ROS domain(s)."

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--domain-id", type=int, action="append", default=[],
                            help="ROS domain to stop shakers on (repeatable; default: $ROS_DOMAIN_ID, else 0, "
                                 "and every domain a live run of this machine holds)")
        parser.add_argument("--namespace", action="append", default=[],
                            help="only the shaker in this namespace, e.g. /rig2 (repeatable; default: all)")
        parser.add_argument("--timeout-s", type=float, default=5.0, help="how long to look for a shaker (s)")

    def main(self, args: argparse.Namespace) -> int:
        if not args.timeout_s > 0:
            raise CliError(f"--timeout-s must be > 0, got {args.timeout_s}")
        domains = args.domain_id or list(dict.fromkeys([environment_domain(), *claimed_domains()]))
        namespaces = ["/" + ns.strip("/") if ns.strip("/") else "/" for ns in args.namespace]
        answered = 0
        with ThreadPoolExecutor(max_workers=len(domains)) as pool:  # every domain at once: none waits for another
            found = list(pool.map(lambda d: stop_on_domain(d, namespaces, args.timeout_s), domains))
        for domain, results in zip(domains, found, strict=True):
            for name, ok, message in results:
                print(f"stop: {name} (domain {domain}): {'OK' if ok else 'FAILED'}: {message}")
            if not any(ok for _, ok, _ in results):
                print(f"stop: no shaker answered on domain {domain}")
            answered += sum(ok for _, ok, _ in results)
        print(f"stop: {answered} shaker(s) stopping")
        return 0 if answered else 1
