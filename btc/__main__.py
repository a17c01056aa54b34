from btc.compiler.cli import main

main()
