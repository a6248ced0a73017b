"""The operator's two joysticks: the InputDevice system and its sources (timeline, Meshcat keyboard/gamepad, LCM)."""
