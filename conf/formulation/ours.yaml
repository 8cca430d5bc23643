# The paper's unified, map-agnostic formulation (eqs. 3-6).
name: ours
normalise: step        # eq. 6 as printed (divide by H_t) | prior (divide by H_0, the paper's
                       # reward-scaling paragraph)
