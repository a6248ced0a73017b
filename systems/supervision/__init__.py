"""The foot-state supervisor: the five support states and their transitions, and the command governor."""
