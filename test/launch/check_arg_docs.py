#!/usr/bin/python3
"""ctest `launch_docs`: every <arg> declared by a file of launch/ has a non-empty doc (the <arg>s
inside an <include> pass values and are not declarations), and `roslaunch --ros-args` (roslaunch's
own arg_dump) lists no argument of any of them as undocumented.
Usage: check_arg_docs.py REPO"""
import glob
import importlib.util
import os
import sys
import xml.etree.ElementTree as ET


def undocumented_in_xml(path):
    """Names of the <arg> declarations of a launch file without a non-empty doc."""
    root = ET.parse(path).getroot()
    passed = {id(a) for include in root.iter("include") for a in include.iter("arg")}
    return [a.get("name") for a in root.iter("arg")
            if id(a) not in passed and not (a.get("doc") or "").strip()]


def undocumented_in_roslaunch(path):
    """What `roslaunch --ros-args` would print as undocumented (includes resolved)."""
    import roslaunch.arg_dump

    args = roslaunch.arg_dump.get_args([path])
    return [name for name, (doc, _) in args.items() if not (doc or "").strip()]


def main(repo):
    # $(find ntk_sac) in the includes: the repository is the package.
    others = os.environ.get("ROS_PACKAGE_PATH", "/usr/share").split(os.pathsep)
    os.environ["ROS_PACKAGE_PATH"] = os.pathsep.join([repo] + [p for p in others if p])
    os.environ.setdefault("ROS_HOME", "/tmp")
    have_roslaunch = importlib.util.find_spec("roslaunch") is not None
    if not have_roslaunch:
        print("roslaunch not importable: checking the XML only")
    files = sorted(glob.glob(os.path.join(repo, "launch", "*.launch")))
    failures = 0
    for path in files:
        name = os.path.relpath(path, repo)
        missing = undocumented_in_xml(path)
        for arg in missing:
            print(f"{name}: <arg name=\"{arg}\"> has no doc")
        failures += len(missing)
        if have_roslaunch:
            listed = undocumented_in_roslaunch(path)
            for arg in listed:
                print(f"{name}: roslaunch --ros-args lists {arg} as undocumented")
            failures += len(listed)
    print(f"launch docs: {len(files)} launch files, {failures} undocumented arguments")
    return 1 if failures or not files else 0


if __name__ == "__main__":
    sys.exit(main(os.path.abspath(sys.argv[1])))
