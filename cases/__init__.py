"""The verification case files (TOML), shipped as package data."""
