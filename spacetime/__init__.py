"""What the ground station and the simulator must agree on, owned by neither.

``clock`` (the injected clocks every loop and timeout uses), ``loader`` (frozen pydantic
models loaded from YAML, errors naming the file and the YAML path), ``world`` (arena walls,
obstacles and the leader's path in local NED), ``frames`` (motion-capture axes <-> NED,
quaternion conventions). This package imports neither ``gcs`` nor ``sitl``; both import it.
"""
