"""MuJoCo replay of plans: an independent physics check (extra ``sim``)."""
