# Standing on ground rolled by 3 deg (a lateral slope); the soles start level.
base: standing
duration: 6.0
ground_tilt_deg: [3.0, 0.0]
