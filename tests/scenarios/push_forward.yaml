base: standing
duration: 4.0
disturbances:
  - {start: 2.0, end: 2.1, body: waist, force: [150.0, 0.0, 0.0]}
