"""Each session's audio-video: the face tracker's camera frames (and a microphone's sound) encoded off the
event loop into the session folder, time-aligned with events.jsonl (docs/recording.md)."""
