"""Tools: the command line, the graph supervisor and the experiment."""
