"""Test-session settings shared by every test module."""

import os

# A run key exported in the developer's shell would make every run of the suite share it
# (tsm-launch uses a key found in its environment); each test run makes its own.
os.environ.pop('TSM_RUN_KEY', None)
