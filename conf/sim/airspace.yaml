# Airspace experiment (SPEC 4). Filled in by the simulator.
name: airspace
