"""``tbg ros``: run the ``tbg_controller`` ROS 2 node (extra ``ros``; rclpy is imported only here,
inside :func:`run`, so ``tbg --help`` and ``tbg ros --help`` work without it)."""

from __future__ import annotations

import argparse

from ..ros._params import CONTROLLER_PARAMS, help_table

NAME = "ros"
HELP = "run the tbg_controller ROS 2 node: arrive at each goal's timestamp (extra ros)"

EPILOG = (
    "topics: subscribes odom (nav_msgs/Odometry) and goal_pose (geometry_msgs/PoseStamped,\n"
    "header.stamp = the arrival time, 0 = now + tf); publishes cmd_vel (Twist, or\n"
    "TwistStamped with stamped:=true), plan (nav_msgs/Path) and status\n"
    "(action_msgs/GoalStatus).\n\n"
    "parameters (--ros-args -p NAME:=VALUE; name, default, unit, meaning):\n"
    + help_table(CONTROLLER_PARAMS)
    + "\n\nexamples: tbg ros --ros-args -p v_max:=0.5 -p w_max:=1.5 -r __ns:=/robot1\n"
    "          tbg ros --ros-args $(tbg calibrate-skid --robot husky)   (a skid steer)\n"
    "see docs/ros.md"
)


def add_ros_args(p: argparse.ArgumentParser, epilog: str) -> None:
    """The ``--ros-args ...`` tail shared by ``tbg ros`` and ``tbg ros-sim``."""
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.epilog = epilog
    p.add_argument(
        "--ros-args",
        dest="ros_args",
        nargs=argparse.REMAINDER,
        default=None,
        metavar="ARG",
        help="ROS 2 arguments, to the end of the line: -p NAME:=VALUE, -r FROM:=TO, "
        "--params-file FILE, --log-level LEVEL",
    )


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``tbg ros``."""
    add_ros_args(p, EPILOG)


def run(args: argparse.Namespace) -> int:
    """Run the node until SIGINT/SIGTERM; exit status 2 for bad parameters."""
    from ..ros import main

    return main([] if args.ros_args is None else ["--ros-args", *args.ros_args])
