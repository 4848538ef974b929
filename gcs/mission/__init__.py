"""The ground-control loop: controller, safety filter, failsafes and the mission runner."""
