# Payload for vm_harness_reports_failure: prints something, then fails with status 3.
echo "failing on purpose"
exit 3
