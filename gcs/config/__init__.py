"""Validated, frozen configuration models of the GCS's files (mission, scenario, site, ...).

Every file under ``mission_configs/`` carries ``fileversion:``; every model forbids unknown keys;
every error names the YAML path of the offending key (``vehicles.alpha.link``). The one YAML
loader and ``ConfigError`` live in ``spacetime.loader``, shared with the simulator.
"""
