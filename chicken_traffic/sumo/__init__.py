"""SUMO crosswalk simulations with Chicken-controlled vehicles and pedestrians (the ``[sumo]`` extra).

``nets`` builds the plain-XML networks of ``sumo_nets/``; ``scenario`` loads and validates the TOML
scenarios; ``demand`` writes their traffic; ``conflicts`` finds vehicle-pedestrian conflicts on the
net; ``pairing`` pairs vehicles with pedestrians; ``policies`` is the registry of vehicle policies and
their speeds; ``envelope`` puts the safety envelope on SUMO's pairs; ``runner`` drives SUMO through
libsumo; ``metrics`` records interactions and writes the outputs; ``sweep`` runs studies of many
runs, ``study`` computes their statistics and ``plots`` draws them.
Nothing here imports SUMO at module import time except ``backend``, which does so in its functions.
"""
