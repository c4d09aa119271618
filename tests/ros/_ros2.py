"""A stand-in for ``ros2 topic pub`` (the pip wheels ship no ``ros2`` CLI), for the doc tests.

It does what ``ros2topic``'s ``pub`` verb does with the arguments docs/ros.md gives it:
the message type named ``pkg/msg/Type`` is imported from ``pkg.msg``; the values are parsed
with ``yaml.safe_load`` (PyYAML, a dependency of rclpy); every key must be a field of the
message (a nested mapping fills a nested message) and every scalar is converted to the
field's type, as ``rosidl_runtime_py.set_message_fields`` does, then assigned through the
generated message's checked setters; with ``--once`` it waits for one matching
subscription (``--wait-matching-subscriptions`` defaults to 1 with ``--once``), publishes
once (reliable QoS, depth 1) and keeps the node alive ``--keep-alive`` s before it exits
(the real CLI's default is 0.1 s; here 1 s, and it waits :data:`SETTLE` s after the match
before it publishes: with the real CLI's timing the one sample was now and then lost in
these tests, on a loaded machine, before the subscriber had matched it). Anything else of the real
CLI is not implemented and is refused. With ``TBG_ROS2_DRY=1`` in the environment it
prints the topic, the type and the filled message as JSON instead of publishing (no DDS).

Usage: ``python _ros2.py topic pub [--once] [-w N] [--keep-alive S] TOPIC TYPE [VALUES]``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import time
from typing import Any

import yaml

#: s between the match and the publication (see main)
SETTLE = 0.3


def set_message_fields(msg: Any, values: dict[str, Any]) -> None:
    """Fill ``msg`` from ``values`` (field name -> value or nested mapping)."""
    fields = msg.get_fields_and_field_types()
    for name, value in values.items():
        if name not in fields:
            raise AttributeError(f"{type(msg).__name__} has no field {name!r}")
        current = getattr(msg, name)
        if isinstance(value, dict):
            if not hasattr(current, "get_fields_and_field_types"):
                raise TypeError(f"field {name!r} is not a message, got a mapping")
            set_message_fields(current, value)
            continue
        kind = type(current)
        if kind is bool and not isinstance(value, bool):
            raise TypeError(f"field {name!r} is a bool, got {value!r}")
        setattr(msg, name, kind(value) if kind in (int, float, str, bool) else value)


def message_to_dict(msg: Any) -> dict[str, Any]:
    """``msg`` as nested dicts of its fields."""
    out: dict[str, Any] = {}
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        out[name] = (
            message_to_dict(value) if hasattr(value, "get_fields_and_field_types") else value
        )
    return out


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="ros2")
    ap.add_argument("command", choices=["topic"])
    ap.add_argument("verb", choices=["pub"])
    ap.add_argument("topic_name")
    ap.add_argument("message_type")
    ap.add_argument("values", nargs="?", default="{}")
    ap.add_argument("-1", "--once", action="store_true")
    ap.add_argument("-w", "--wait-matching-subscriptions", type=int, default=None)
    ap.add_argument("--keep-alive", type=float, default=1.0)
    a = ap.parse_args(argv)
    if not a.once:
        ap.error("only --once is implemented")
    pkg, sub, name = a.message_type.split("/")
    msg_type = getattr(importlib.import_module(f"{pkg}.{sub}"), name)
    values = yaml.safe_load(a.values)
    if not isinstance(values, dict):
        ap.error(f"the values must be a YAML mapping, got {a.values!r}")
    msg = msg_type()
    try:
        set_message_fields(msg, values)
    except Exception as exc:
        print(f"Failed to populate field: {exc}", file=sys.stderr)
        return 1
    if os.environ.get("TBG_ROS2_DRY") == "1":
        print(
            json.dumps({"topic": a.topic_name, "type": a.message_type, "msg": message_to_dict(msg)})
        )
        return 0

    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    rclpy.init()
    node = rclpy.create_node("_ros2cli_pub")
    pub = node.create_publisher(
        msg_type, a.topic_name, QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
    )
    wait = 1 if a.wait_matching_subscriptions is None else a.wait_matching_subscriptions
    while pub.get_subscription_count() < wait:
        rclpy.spin_once(node, timeout_sec=0.05)
    # unlike the real CLI, give the subscribers' side of discovery time to match this
    # writer before the one sample goes out
    end = time.monotonic() + SETTLE
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.02)
    print(f"publisher: beginning loop\npublishing #1: {msg}\n", flush=True)
    pub.publish(msg)
    end = time.monotonic() + a.keep_alive
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.02)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
