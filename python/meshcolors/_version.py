"""The package version: the one number of the project (CMakeLists.txt's project() reads it)."""
__version__ = "0.1.0"
