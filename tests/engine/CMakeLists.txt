# goniod's run engine (owner: the engine's tests).
