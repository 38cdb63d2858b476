#!/usr/bin/env python3
"""launch-prefix of every rostest's test program: runs it and, if it ends with a non-zero status,
adds a failed test case to its gtest XML results.

rostest judges a test program only by those results, which gtest writes when the tests end, before
the program does: a program that dies afterwards (a crash while tearing down, a sanitizer report at
exit) would otherwise pass.
"""
import signal
import subprocess
import sys
import xml.etree.ElementTree as ET


def results_file(args):
    for a in args:
        if a.startswith("--gtest_output=xml:"):
            return a[len("--gtest_output=xml:"):]
    return None


def record_failure(path, program, status):
    how = ("killed by signal %d" % -status) if status < 0 else ("exit status %d" % status)
    message = "%s ended with %s after its tests" % (program, how)
    try:
        tree = ET.parse(path)
        root = tree.getroot()
    except (OSError, ET.ParseError):
        root = ET.Element("testsuites")
        tree = ET.ElementTree(root)
    suites = root if root.tag == "testsuites" else None
    if suites is None:  # a lone <testsuite>: wrap it
        suites = ET.Element("testsuites")
        suites.append(root)
        tree = ET.ElementTree(suites)
    suite = ET.SubElement(suites, "testsuite", name="process", tests="1", failures="1",
                          errors="0")
    case = ET.SubElement(suite, "testcase", name="exit_status", classname="process")
    ET.SubElement(case, "failure", message=message).text = message
    for key in ("tests", "failures"):
        suites.set(key, str(int(suites.get(key, "0")) + 1))
    tree.write(path, encoding="utf-8", xml_declaration=True)
    print("check_exit: " + message, file=sys.stderr)


def main(args):
    if not args:
        print("usage: check_exit.py PROGRAM [ARGS...]", file=sys.stderr)
        return 2
    child = subprocess.Popen(args)
    for sig in (signal.SIGINT, signal.SIGTERM):  # roslaunch stops the test through its prefix
        signal.signal(sig, lambda number, frame: child.send_signal(number))
    status = child.wait()
    path = results_file(args)
    if status != 0 and path:
        record_failure(path, args[0], status)
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
