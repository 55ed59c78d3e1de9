"""SUMO crosswalk simulations with Chicken-controlled vehicles and pedestrians (the ``[sumo]`` extra).

``nets`` builds the plain-XML networks of ``sumo_nets/``; ``scenario`` loads and validates the TOML
scenarios; ``demand`` writes their traffic; ``conflicts`` finds vehicle-pedestrian conflicts on the
net; ``policies`` turns decisions into speeds; ``runner`` drives SUMO through libsumo; ``metrics``
records interactions and writes the outputs; ``study`` and ``plots`` compare policies.
Nothing here imports SUMO at module import time except ``backend``, which does so in its functions.
"""
