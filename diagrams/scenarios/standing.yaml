# The humanoid standing in half-sitting on flat ground, nobody at the joysticks.
description: >
  Half-sitting, both soles flat, CoM above the centre of the feet; no operator input.
duration: 10.0
plant: {time_step: 0.005, discrete_contact_approximation: lagged}
