fn step(s) { 0.0 }
