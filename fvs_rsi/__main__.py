from fvs_rsi.cli import main

raise SystemExit(main())
