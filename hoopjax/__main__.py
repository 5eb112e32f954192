from hoopjax.cli import console_main

console_main()
