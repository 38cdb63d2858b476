#!/usr/bin/python3
"""ctest `config_documented`: every private parameter a node reads (param(pnh, "name", ...) and
int_list_param(pnh, "name", ...) in its source) is a key of its config/<node>.yaml with a comment,
and the file has no key the node does not read.
Usage: check_documented.py REPO"""
import re
import sys

# node source -> its parameter file (nodes whose parameters are read this way)
NODES = {
    "src/ros/experiment_node.cpp": "config/experiment.yaml",
    "src/ros/pretrain_node.cpp": "config/pretrain.yaml",
    "src/ros/random_agent.cpp": "config/random_agent.yaml",
}


def main(repo):
    failures = 0
    for source, config in NODES.items():
        code = open(f"{repo}/{source}").read()
        read = set(re.findall(r'param\(\s*pnh_?\s*,\s*"([a-z_0-9]+)"', code))
        keys = {}
        for line in open(f"{repo}/{config}"):
            m = re.match(r"([a-z_0-9]+):(.*)$", line)
            if m:
                keys[m.group(1)] = "#" in m.group(2)
        for name in sorted(read - keys.keys()):
            print(f"{config}: no key {name}, which {source} reads")
            failures += 1
        for name in sorted(keys.keys() - read):
            print(f"{config}: key {name} is not read by {source}")
            failures += 1
        for name in sorted(k for k, commented in keys.items() if not commented):
            print(f"{config}: key {name} has no comment")
            failures += 1
        print(f"{config}: {len(keys)} keys, {len(read)} parameters read")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
