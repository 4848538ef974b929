"""Validated, frozen configuration models of the GCS's files (mission, site, sim, ...).

Every file under ``mission_configs/`` carries ``fileversion:``; every model forbids unknown keys;
every error names the YAML path of the offending key (``vehicles.alpha.link``). The one YAML
loader and ``ConfigError`` live in ``spacetime.loader``, shared with the simulator; the scenario
file, which only the learning side reads, is ``gcs.rl.scenario``.
"""
