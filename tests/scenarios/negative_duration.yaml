base: standing
duration: -1.0
