"""ros2 launch hydraulic_sim_pkg rig.launch.py [config:=FILE] [realtime:=true] [duration:=S]
[namespace:=NS] [absent:=sensor] [record:=BAG] [record_all:=true] [monitor:=true]
[layout:=coupled|separate]

The rig's node graph as a ROS 2 launch description, for a full ROS install (``ros2 launch``);
the same processes and parameters as ``rig_launch`` / ``run_rig.sh`` (``nodes.params``):
one node per component, named after it (a tank hosted by its one neighbour; with
``layout:=coupled``, the default, the components joined by lines shorter than two exchange
steps or by scalar signals in one ``lockstep_node``), every node reading the same rig
config; optionally the bag recorder and the residual monitor.
``rig_launch`` stays the tool for tests and CI: it also collects the nodes' summaries and
stops the recorder after the lockstep nodes.
"""

from __future__ import annotations

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "hydraulic_sim_pkg"
TRUE = ("1", "true", "yes", "on")


def _nodes(context, *_args, **_kwargs):
    from hydraulic_sim_pkg.nodes.launcher import recorder_topics, step_topics
    from hydraulic_sim_pkg.nodes.params import coupled_groups, params_document, plan_processes
    from hydraulic_sim_pkg.sim.config import load_config
    from hydraulic_sim_pkg.sim.rig import build_rig

    arg = {name: LaunchConfiguration(name).perform(context) for name in (
        "config", "realtime", "duration", "namespace", "absent", "record", "record_all",
        "monitor", "overrides", "layout")}
    config = os.path.abspath(arg["config"])
    overrides = [s for s in arg["overrides"].split(";") if s]
    rig = build_rig(load_config(config, overrides))
    absent = [s for s in arg["absent"].split(",") if s]
    groups = coupled_groups(rig, absent) if arg["layout"] != "separate" else []
    procs = plan_processes(rig, absent=absent, groups=groups)
    extra = {"wait_for_nodes": ",".join(p.name for p in procs)}
    if groups:  # every component's ports topic, as in the separate layout
        extra["publish_hosted"] = True
    if arg["record"]:
        extra["recorder"] = "bag_recorder"
    params_document(config, procs, namespace=arg["namespace"],
                    duration=float(arg["duration"] or 0.0),
                    realtime=arg["realtime"].lower() in TRUE, absent=absent,
                    overrides=overrides, extra=extra)
    ns = arg["namespace"].strip("/")
    out = []
    if arg["record"]:
        rec = {"bag": os.path.abspath(arg["record"]), "exchange_step": rig.exchange_step,
               "step_topics": ",".join(step_topics(procs, rig))}
        if arg["record_all"].lower() in TRUE:
            rec["all"] = True
        else:
            rec["topics"] = ",".join(recorder_topics(procs, rig, absent=absent,
                                                     monitor=arg["monitor"].lower() in TRUE,
                                                     publish_hosted=bool(groups)))
        out.append(Node(package=PACKAGE, executable="bag_recorder", name="bag_recorder",
                        namespace=ns, parameters=[rec], output="screen"))
    if arg["monitor"].lower() in TRUE:
        out.append(Node(package=PACKAGE, executable="residual_monitor_node",
                        name="residual_monitor", namespace=ns, output="screen",
                        parameters=[{"config": config, "overrides": ";".join(overrides)}]))
    lockstep = [Node(package=PACKAGE, executable=spec.executable, name=spec.name,
                     namespace=ns, parameters=[spec.parameters], output="screen")
                for spec in procs]
    left = {id(n) for n in lockstep}

    def one_ended(event, _context):
        left.discard(id(event.action))
        if not left:  # the run is over: the recorder closes the bag on the SIGINT that follows
            return [EmitEvent(event=Shutdown(reason="every lockstep node has ended"))]
        return None

    handlers = [RegisterEventHandler(OnProcessExit(target_action=n, on_exit=one_ended))
                for n in lockstep]
    return out + lockstep + handlers


def generate_launch_description() -> LaunchDescription:
    default = os.path.join(get_package_share_directory(PACKAGE), "config", "thesis_rig.yaml")
    args = [
        DeclareLaunchArgument("config", default_value=default, description="rig YAML"),
        DeclareLaunchArgument("realtime", default_value="false",
                              description="pace to the wall clock (beside the real rig)"),
        DeclareLaunchArgument("duration", default_value="0", description="s; 0: the config's"),
        DeclareLaunchArgument("namespace", default_value="", description="the rig's namespace"),
        DeclareLaunchArgument("absent", default_value="",
                              description="components not run, e.g. sensor (a real driver)"),
        DeclareLaunchArgument("record", default_value="", description="bag directory"),
        DeclareLaunchArgument("record_all", default_value="false",
                              description="record every topic of the namespace"),
        DeclareLaunchArgument("monitor", default_value="false",
                              description="start the residual monitor"),
        DeclareLaunchArgument("overrides", default_value="",
                              description="config overrides KEY=VALUE, ';' separated"),
        DeclareLaunchArgument("layout", default_value="coupled",
                              description="coupled: components joined by lines shorter than "
                                          "two exchange steps or by scalar signals in one "
                                          "process; separate: one "
                                          "process per component"),
    ]
    return LaunchDescription([*args, OpaqueFunction(function=_nodes)])
