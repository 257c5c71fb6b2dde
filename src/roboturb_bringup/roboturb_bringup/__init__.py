"""The Roboturb cell as a whole: the main job and its report, the launcher, the studies."""
