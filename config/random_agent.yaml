# random_agent parameters (private). Defaults in code.
seed: 0                    # seed of the uniform action generator
max_steps: 0               # 0: unlimited; N: stop (and report steps/s) after N actions
report_every: 10.0         # wall seconds between throughput reports (0: only at the end)
shutdown_when_done: true   # shut down after max_steps
