"""Scenario and campaign configs, the runner and the result store."""
