"""``tbg ros-sim``: run ``tbg_sim``, a simulated unicycle for ``tbg ros`` (extra ``ros``)."""

from __future__ import annotations

import argparse

from ..ros._params import SIM_PARAMS, help_table
from .ros import add_ros_args

NAME = "ros-sim"
HELP = "run tbg_sim, a simulated robot that obeys cmd_vel and publishes odom (extra ros)"

EPILOG = (
    "topics: subscribes cmd_vel (geometry_msgs/Twist, or TwistStamped with stamped:=true) and\n"
    "~/set_pose (geometry_msgs/PoseStamped: move the robot, a push); publishes odom\n"
    "(nav_msgs/Odometry). plant:=unicycle (default): between commands the robot follows the\n"
    "exact arc of the last one. plant:=physics (extra physics): a PyBullet robot (robot:=diffbot\n"
    "or husky) at physics_hz, its torque-limited wheel motors given the wheel speeds of each\n"
    "cmd_vel, stepped in real time; odom is its true axle-centre pose and twist.\n\n"
    "parameters (--ros-args -p NAME:=VALUE; name, default, unit, meaning):\n"
    + help_table(SIM_PARAMS)
    + "\n\nexamples: tbg ros-sim --ros-args -p x:=-2.0 -p y:=1.0 -p theta:=0.3\n"
    "          tbg ros-sim --ros-args -p plant:=physics -p robot:=husky -p x:=-2.0\n"
    "          (and for the husky, a skid steer: tbg ros --ros-args $(tbg calibrate-skid\n"
    "          --robot husky), its calibrated no-slip point and turn gain)\n"
    "see docs/ros.md"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``tbg ros-sim``."""
    add_ros_args(p, EPILOG)
    p.set_defaults(command="ros_sim")  # the module's name, for the dispatch in cli.main


def run(args: argparse.Namespace) -> int:
    """Run the simulated robot until SIGINT/SIGTERM."""
    from ..ros import sim_main

    return sim_main([] if args.ros_args is None else ["--ros-args", *args.ros_args])
