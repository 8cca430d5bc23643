# Classical protocol: fixed mission hyperparameters.
name: static
f_th: 0.4
l_gp: 0.35
f_th_range: null
l_gp_range: null
