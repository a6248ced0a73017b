base: standing
duraton: 3.0
