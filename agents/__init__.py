"""The two robot agents (gesturer, observer) and the pure planning library they share."""
