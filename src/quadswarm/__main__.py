"""``python -m quadswarm``: the command line (:mod:`quadswarm.cli`), as the ``quadswarm``
command runs it (:mod:`quadswarm_entry`)."""

from quadswarm_entry import main

main()
