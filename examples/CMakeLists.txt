# Example programs (see README.md).
