#!/usr/bin/python3
"""The reference agents' saved learner (scripts/pytorch_sac_agent.py learner_state) restores it
exactly: after a save and a load into a learner of another seed, every parameter, the target
networks and log_alpha are equal, SAC+AE's conv weights stay tied, and one more update on the same
batch and noise gives the same parameters bit for bit (so the Adam moments came back too).
Usage: check_learner_state.py SCRIPTS_DIR state|pixels (needs python3-torch and the devel space)"""
import io
import sys

import torch

sys.path.insert(0, sys.argv[1])
from pytorch_sac_agent import Sac, learner_state, load_learner_state  # noqa: E402
from pytorch_sac_ae import SacAe  # noqa: E402

pixels = sys.argv[2] == "pixels"
shape = (9, 16, 16) if pixels else (5,)


def make(seed):
    if pixels:
        return SacAe(shape, 1, {"hidden": [16], "feature_dim": 8}, 0, seed)
    return Sac(shape[0], 1, [16, 16], 8, seed)


def update(learner, batch, step):
    torch.manual_seed(100 + step)
    if pixels:
        learner.update(*batch, step)
    else:
        learner.update(type("Fixed", (), {"sample": lambda self, n: batch})(), step)


def parameters(learner):
    return {(m, k): v.clone() for m, mod in vars(learner).items() if isinstance(mod, torch.nn.Module)
            for k, v in mod.state_dict().items()} | {("log_alpha", ""): learner.log_alpha.detach().clone()}


gen = torch.Generator().manual_seed(0)
obs = torch.rand((8,) + shape, generator=gen) * (255 if pixels else 1)
batch = (obs, torch.rand(8, 1, generator=gen) * 2 - 1, torch.rand(8, 1, generator=gen), obs.flip(0))
first = make(1)
for step in range(3):
    update(first, batch, step)
saved = io.BytesIO()
torch.save(learner_state(first), saved)
second = make(2)
load_learner_state(second, torch.load(io.BytesIO(saved.getvalue())))
failures = []
if any(not torch.equal(v, parameters(second)[k]) for k, v in parameters(first).items()):
    failures.append("the loaded parameters differ from the saved ones")
if pixels and second.actor.encoder.convs[0].weight is not second.critic.encoder.convs[0].weight:
    failures.append("the actor's conv weights are no longer the critic's")
update(first, batch, 4)
update(second, batch, 4)
if any(not torch.equal(v, parameters(second)[k]) for k, v in parameters(first).items()):
    failures.append("an update after the load differs from one without the save (optimiser state?)")

print("\n".join(failures) or "learner state round trip: exact (%s)" % sys.argv[2])
sys.exit(1 if failures else 0)
