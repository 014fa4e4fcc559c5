"""Bring the USM node graph up: the graph as data, the scenario runner, the launch files."""
