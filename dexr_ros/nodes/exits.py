"""Exit codes of a node that a restart cannot help: the bringup gives up on it at once and
stops the run, saying why."""
BAD_PARAMETERS = 2      # its parameters were refused: the same ones would be refused again
WRITE_FAILED = 3        # its run files could not be written (a full disk): free space, resume

NO_RESTART = {BAD_PARAMETERS: 'refused its parameters',
              WRITE_FAILED: 'could not write its run files'}
