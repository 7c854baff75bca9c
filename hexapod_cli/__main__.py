from hexapod_cli import entry

entry()
