"""Applications on top of the library: ``inspect``'s overview and the paper's study."""
