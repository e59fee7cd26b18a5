"""dac: collision avoidance for dense unmanned airspace with deep corrections.

A rebuild of Li, Egorov & Kochenderfer (2019) as a reproducible study: a pairwise MDP solved
by value iteration, utility decomposition for many intruders, a DQN-trained correction, and
airspace simulations measured with the paper's metrics.
"""

__version__ = "0.1.0"
