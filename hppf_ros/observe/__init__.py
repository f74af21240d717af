"""Per-camera observations for the likelihoods: foreground, edges, colour."""
