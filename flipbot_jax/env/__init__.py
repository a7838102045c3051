"""The environment: scenes, the swipe and the attempt written once over any physics backend,
reset / step."""
