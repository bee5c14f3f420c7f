"""Speech: ABNF pose grammar, Vosk recognition, audio sources and the labeler."""
