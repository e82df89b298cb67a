"""moderngl rendering of the level and the droplet: window or headless, HUD, PNG and video."""
