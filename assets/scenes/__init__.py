"""The scene files of assets/scenes, installed as package data."""
