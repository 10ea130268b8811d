"""The ``rsolc`` command line: thin commands over the rsolc library."""
