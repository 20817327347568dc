"""Scenes: the TOML description of a simulation, checked and resolved to SI."""

from .loader import Scene, default_scene_text, load_scene, parse_override

__all__ = ["Scene", "load_scene", "default_scene_text", "parse_override"]
