# The paper's Varying protocol: hyperparameters drawn per mission.
name: varying
f_th: null
l_gp: null
f_th_range: [0.0, 0.8]
l_gp_range: [0.15, 0.55]
