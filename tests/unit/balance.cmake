# Yamane's balance controller: pole placement, LQR, the pendulum controller.
skinwbc_unit_test(balance_test skinwbc_balance_control skinwbc_malloc_counter)
