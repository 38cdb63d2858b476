#!/usr/bin/python3
"""Ends once every agent of a launch has ended, so that a launch of agents that are not required
(multi_seed.launch) ends by itself: started with required="true", its exit makes roslaunch shut
the remaining nodes down with SIGINT, on which rosbag record closes its bags.

Private parameters:
  agents           agent_node names (relative names: in this node's namespace)
  run_dirs         their run directories (`out`), in the same order
  period           seconds between checks (1.0)
  startup_timeout  seconds after which an agent never seen on the master counts as ended (120)
  grace            seconds waited after the last agent, so that the recorders write its last
                   statistics before the shutdown (2.0)

An agent has ended when its run directory's checkpoint.safetensors has the metadata
loop.done = "1" (what agent_node writes when training is finished), or when its node has been
seen on the master and is now gone or no longer answers. Exit status: 0 when every run is done,
1 when some agent ended without finishing (its directory is named).
"""
import json
import os
import struct
import sys
import time
import xmlrpc.client

import rosgraph
import rospy


def run_done(run_dir):
    """True when run_dir/checkpoint.safetensors says training is finished (written whole: the
    agent renames a complete file into place)."""
    try:
        with open(os.path.join(run_dir, "checkpoint.safetensors"), "rb") as f:
            (length,) = struct.unpack("<Q", f.read(8))
            if length > 100_000_000:
                return False
            header = json.loads(f.read(length))
        return header.get("__metadata__", {}).get("loop.done") == "1"
    except (OSError, ValueError, struct.error):
        return False


def node_alive(master, name):
    """True when the node is registered and answers on its XML-RPC API."""
    try:
        uri = master.lookupNode(name)
    except rosgraph.MasterError:
        return False
    try:
        xmlrpc.client.ServerProxy(uri).getPid(rospy.get_name())
        return True
    except (OSError, xmlrpc.client.Error):
        return False


def main():
    rospy.init_node("wait_for_agents")
    namespace = rospy.get_namespace()
    agents = [rosgraph.names.resolve_name(a, namespace) for a in rospy.get_param("~agents")]
    run_dirs = [str(d) for d in rospy.get_param("~run_dirs")]
    if len(agents) != len(run_dirs):
        rospy.logfatal("~agents and ~run_dirs differ in length (%d, %d)", len(agents),
                       len(run_dirs))
        return 1
    period = float(rospy.get_param("~period", 1.0))
    startup_timeout = float(rospy.get_param("~startup_timeout", 120.0))
    grace = float(rospy.get_param("~grace", 2.0))
    master = rosgraph.Master(rospy.get_name())
    start = time.monotonic()
    seen = set()
    ended = {}  # agent -> done
    rospy.loginfo("waiting for %s", ", ".join(agents))
    while len(ended) < len(agents):
        for agent, run_dir in zip(agents, run_dirs):
            if agent in ended:
                continue
            if run_done(run_dir):
                ended[agent] = True
                rospy.loginfo("%s: training done (%s)", agent, run_dir)
            elif node_alive(master, agent):
                seen.add(agent)
            elif agent in seen or time.monotonic() - start > startup_timeout:
                # The agent may have finished between the two checks above.
                ended[agent] = run_done(run_dir)
                if ended[agent]:
                    rospy.loginfo("%s: training done (%s)", agent, run_dir)
                else:
                    rospy.logerr("%s ended before its training was done (%s)", agent, run_dir)
        if len(ended) < len(agents):
            time.sleep(period)  # wall time: the simulators publish no /clock here
        if rospy.is_shutdown():
            return 1
    time.sleep(grace)
    done = all(ended.values())
    rospy.loginfo("every agent has ended (%s): shutting the launch down",
                  "all runs done" if done else "some runs not done")
    return 0 if done else 1


if __name__ == "__main__":
    sys.exit(main())
