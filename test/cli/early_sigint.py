#!/usr/bin/python3
"""ctest `early_sigint`: `ntk_sac train` and `collect` install their SIGINT handler before they
read or write any file (strace shows the order), and a SIGINT at any moment of their start-up (as
Ctrl-C sends it) is a clean stop (status 130, a checkpoint or a closed bag), or, if it lands before
main() (while the dynamic loader maps the libraries), kills the program before it wrote anything.
Usage: early_sigint.py NTK_SAC TMPDIR"""
import os
import re
import shutil
import signal
import subprocess
import sys
import time


def run(args, delay):
    child = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(delay)
    child.send_signal(signal.SIGINT)
    out = child.communicate()[0].decode(errors="replace")
    return child.returncode, out


def handler_first(args):
    """Whether rt_sigaction(SIGINT, handler) comes before the first open of a file other than a
    shared library or a /sys, /proc entry (the task's model, presets, the outputs)."""
    trace = subprocess.run(["strace", "-f", "-e", "trace=rt_sigaction,openat,mkdir"] + args,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE).stderr.decode()
    for line in trace.splitlines():
        if re.search(r"rt_sigaction\(SIGINT, \{sa_handler=0x", line):
            return True, line
        m = re.search(r'(openat\(AT_FDCWD|mkdir\()"?,? ?"([^"]+)"', line)
        if m and "ENOENT" not in line and not re.search(r"\.so(\.|$)|^/(sys|proc)/",
                                                        m.group(2)):
            return False, line
    return False, "no SIGINT handler installed"


def main(binary, tmp):
    failures = 0
    for args in ([binary, "train", "--task", "cartpole_swingup", "--steps", "10", "--out",
                  os.path.join(tmp, "traced_run")],
                 [binary, "collect", "--task", "cartpole_swingup", "--episodes", "1", "--out",
                  os.path.join(tmp, "traced.bag")]):
        ok, line = handler_first(args)
        print("%s: %s" % (args[1], "the SIGINT handler comes first" if ok else
                          "FAIL: opened before the SIGINT handler: " + line.strip()[:160]))
        failures += not ok
    run_dir, bag = os.path.join(tmp, "early_run"), os.path.join(tmp, "early.bag")
    commands = {
        "train": ([binary, "train", "--task", "cartpole_swingup", "--steps", "100000", "--hidden",
                   "32,32", "--batch", "32", "--threads", "1", "--out", run_dir],
                  [run_dir], "interrupted at step", os.path.join(run_dir, "checkpoint.safetensors")),
        "collect": ([binary, "collect", "--task", "cartpole_swingup", "--episodes", "100000",
                     "--out", bag], [bag, bag + ".active"], "collect: interrupted", bag),
    }
    for name, (args, outputs, clean, result) in commands.items():
        for delay in [0.0, 0.01, 0.02, 0.04, 0.08, 0.15]:
            for path in outputs:
                shutil.rmtree(path, ignore_errors=True) if os.path.isdir(path) else (
                    os.path.exists(path) and os.remove(path))
            status, out = run(args, delay)
            if status == 130 and clean in out and os.path.exists(result):
                outcome = "clean stop"
            elif status == -signal.SIGINT and not any(os.path.exists(p) for p in outputs):
                outcome = "killed before main, nothing written"
            else:
                outcome = None
            print("%s: SIGINT after %.3f s: %s" % (name, delay, outcome or "FAIL: status %d, %s"
                                                   % (status, out.strip()[-200:])))
            failures += outcome is None
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
