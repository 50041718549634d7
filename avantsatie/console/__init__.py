"""The operator's console: the installation watched and steered from a phone (README "Operator console")."""
