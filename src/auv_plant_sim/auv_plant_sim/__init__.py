"""The AUV plant: eqs. (1)-(3), fixed-step RK4 for one run and a batch of runs, disturbances
(numpy only), and the plant node (``plant_node``: the graph's clock, in the nodes layer).
"""
