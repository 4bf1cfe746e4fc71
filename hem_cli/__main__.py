from hem_cli.cli import main

main()
