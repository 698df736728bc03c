"""The control console: the facility flown in real time (facility), served to a browser (server)."""
