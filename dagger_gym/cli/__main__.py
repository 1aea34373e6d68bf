"""``python -m dagger_gym.cli``: the ``dagger-gym`` command."""

from dagger_gym.cli import main

raise SystemExit(main())
