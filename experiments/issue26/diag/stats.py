import sys

import numpy as np

from staticmap.datasets import open_sequence
from mambamos.labels import MOS_MOVING, mos_classes

names = {252:"car",258:"van",257:"bus",259:"other(trailer/fence/generic)",254:"person",253:"cyclist"}
for p in sys.argv[1:]:
    s = open_sequence(p); tot = 0; n = 0; near = 0; far=0; by = {}; ign = 0; ninst = set()
    for f in range(0, len(s), 3):
        sc = s[f]; cls = mos_classes(sc.labels); mv = cls == MOS_MOVING; r = np.linalg.norm(sc.points, axis=1)
        n += len(cls); tot += mv.sum(); near += (mv & (r < 10)).sum(); far += (mv & (r > 50)).sum(); ign += (cls == 0).sum()
        for v, c in zip(*np.unique(sc.labels[mv] & 0xFFFF, return_counts=True)): by[int(v)] = by.get(int(v), 0) + int(c)
        ninst |= set(np.unique(sc.labels[mv] >> 16).tolist())
    print(p.split('/')[-1], f"moving {100*tot/n:.2f}% <10m {100*near/max(tot,1):.0f}% >50m {100*far/max(tot,1):.1f}% ignored {100*ign/n:.1f}% inst {len(ninst)}", {names.get(k,k): round(100*v/max(tot,1)) for k, v in sorted(by.items())})
