from isostat.cli import console_main

console_main()
