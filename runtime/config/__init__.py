"""Typed, strict configuration: `load_config(path, overrides)` returns a validated `RobotConfig` or raises
`ConfigError` naming the file, line and field of every problem."""
from runtime.config.errors import ConfigError, ConfigIssue
from runtime.config.loader import load_config
from runtime.config.schema import RobotConfig

__all__ = ["ConfigError", "ConfigIssue", "load_config", "RobotConfig"]
