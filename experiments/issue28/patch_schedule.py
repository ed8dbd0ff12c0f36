"""Shorten a run's OneCycle schedule in last.pt to N steps (the LR at the saved step follows N).

The ft7 run started with --steps 1000 and, the shared cores being slower than planned (4-9 s a
step), was stopped at its step-162 checkpoint, shortened with this to 700 steps and resumed with
STEPS=700 (experiments/issue28/logs/ft7_train_events.txt)::

    python experiments/issue28/patch_schedule.py RUN/last.pt 700
"""

import sys

import torch

path, n = sys.argv[1], int(sys.argv[2])
state = torch.load(path, map_location="cpu", weights_only=True)
sch = state["scheduler"]
old = sch["total_steps"]
sch["total_steps"] = n
sch["_schedule_phases"][0]["end_step"] = float(0.05 * n) - 1
sch["_schedule_phases"][1]["end_step"] = n - 1
torch.save(state, path)
print("step", state["step"], "schedule", old, "->", n)
