"""`python -m avantsatie review SESSION --out DIR`: a session seen again, without the robot — the webcam's
video, the robot drawn from servo_goals.csv and the projector screen drawn from the events, in sync,
over a clickable timeline of the events (docs/recording.md)."""
