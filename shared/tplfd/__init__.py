"""tplfd: task-parameterised learning from demonstration for a UR5 cobot.

Subpackages (the maths knows no bus):
    tplfd.learn    TP-GMM, ring Gaussians, TP-GMR, frame grouping (Alg. 1), relevance (Alg. 2), cut-in
    tplfd.vision   visual features, matching, hand detector, camera (pixel -> table)
    tplfd.motion   UR5 kinematics (Pinocchio), jerk-limited trajectories (TOPP-RA, averaged in time)
    tplfd.sim      simulated work cell: scenes, tasks, scripted demonstrator, simulated UR5
    tplfd.bus      Zenoh key space, message types, service base
    tplfd.record   MCAP recording and replay
    tplfd.teach_flow, tplfd.reproduce_flow  the two flows, used by the CLI and the services
    tplfd.pipeline  both flows' public names under one import

Outside the library (nothing above imports them):
    tplfd.bench    the benchmarks of ``tplfd bench AREA`` (timings live there, never in tests)
    tplfd.tools    the simulated cell driven over the bus (the demo), the sample recording, the
                   hand detector's training
"""

import os

# One OpenBLAS thread unless the user says otherwise (before numpy is first imported): our matrices
# are small (6 x 6 Jacobians, a few hundred 128-d descriptors, 6-column splines), where OpenBLAS's
# worker threads cost more than they share: on the loaded 2-core machine a 119 x 198 descriptor
# distance took 18 ms of CPU with them and 0.3 ms without; `tplfd reproduce` 190 -> 130 ms of CPU.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# One OpenMP thread too (before torch is first imported), for the same reason: torch runs the hand
# detector's small CNN on OpenMP (and MKL) threads, one per core, which spin while they wait; on the
# loaded 2-core machine one 720 x 960 detection took 770-1490 ms wall and 150-240 ms of CPU with
# them, 66-71 ms wall and 11 ms of CPU without (issue 13). OpenCV uses pthreads, not OpenMP.
os.environ.setdefault("OMP_NUM_THREADS", "1")

__version__ = "0.1.0"
