# Given to PySwarms through LOG_CFG so that it neither reconfigures the
# root logger nor writes report.log into the working directory.
version: 1
disable_existing_loggers: false
