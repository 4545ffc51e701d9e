from maglevctl.cli import main

main()
