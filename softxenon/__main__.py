from softxenon.cli import main

raise SystemExit(main())
