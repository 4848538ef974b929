"""Validated, frozen configuration models and the one YAML loader.

Every file under ``mission_configs/`` carries ``fileversion:``; every model forbids unknown keys;
every error names the YAML path of the offending key (``vehicles.alpha.link``).
"""

from gcs.config.loader import ConfigError, load_yaml_model

__all__ = ["ConfigError", "load_yaml_model"]
