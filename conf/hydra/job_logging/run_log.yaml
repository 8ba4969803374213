# Hydra's job logging (hydra/job_logging/default.yaml) plus this package's logger: the run's
# lines (its directory, each evaluation, the summary) as plain text on stdout, and everything
# with its time in the run's log file, <run dir>/<algo>_<env>.log (hydra.job.name).
version: 1
formatters:
  simple:
    format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
  plain:
    format: '%(message)s'
handlers:
  console:
    class: logging.StreamHandler
    formatter: simple
    stream: ext://sys.stdout
  plain_console:
    class: logging.StreamHandler
    formatter: plain
    stream: ext://sys.stdout
  file:
    class: logging.FileHandler
    formatter: simple
    filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
root:
  level: INFO
  handlers: [console, file]
loggers:
  torchrl_select:
    level: INFO
    handlers: [plain_console, file]
    propagate: false
  torchrl_select.run_log:  # the run's log file only (what the app also prints on stderr)
    handlers: [file]
    propagate: false
disable_existing_loggers: false
