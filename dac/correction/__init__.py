"""Deep correction of the utility-decomposition CAS (paper section "Deep Correction").

env.py      training environment (vectorised batch + Gymnasium wrapper)
network.py  the correction network delta(s, a; theta) and the corrected value
replay.py   uniform and prioritized replay buffers
dqn.py      the DQN training loop with the correction in the TD target
policy.py   the trained-network artifact and the corrected policy used by the CAS
"""
