"""highway-env plugin: the gymnasium environment ``chicken_traffic/Crosswalk-v0``.

A straight road with a crosswalk, built on highway-env's own road, lane, vehicle, observation,
action and rendering classes. Pedestrians cross as road objects and play Sequential Chicken through
the core decision module; IDM vehicles get Chicken speed modulation; the agent drives the ego
vehicle, by default with ``Discrete(2)`` = {0: FAST, 1: SLOW}.

Importing this package is cheap: highway-env is imported by :mod:`chicken_traffic.highway.env`
only. Needs the ``[highway]`` extra.
"""
