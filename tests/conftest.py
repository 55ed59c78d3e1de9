import os
import signal

from hypothesis import settings

# CI runs the same examples every time; locally hypothesis explores afresh.
settings.register_profile("ci", derandomize=True, deadline=None, max_examples=150)
settings.register_profile("dev", deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

# A shell that starts the suite in the background (or a CI runner) may hand it SIGINT ignored, and
# an ignored signal stays ignored in every child: the Ctrl-C tests' commands would never see theirs.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
