"""The application: the command line, the report, the outputs, scenario files, the cache and the execution of tasks."""
