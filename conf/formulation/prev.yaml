# Map-specific baselines: prev-C (continuous) / prev-D (discrete).
name: prev
beta: 1.0              # prev-C: Î = {mu + beta * sigma >= f_th}
undecided_margin: 0.05 # prev-D: weight 0.5 while |p_I - prior| <= margin
