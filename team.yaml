# GP2 group members: the ONE file the group edits for names, e-mails and contributions.
#
#   make team         writes them into group_gp2/README.md (the contributions section), the
#                     <maintainer> tags of group_gp2/package.xml and group_gp2_interfaces/package.xml,
#                     and the maintainer fields of group_gp2/setup.py
#   make submission   refuses while any value below still contains the word PLACEHOLDER
#
# Groups have 2 or 3 members: delete the third entry if you are two.
# contributions: 2 to 4 sentences on what this member personally wrote, debugged, tested or
# documented (the course's README requirement).
members:
  - name: PLACEHOLDER Member 1 full name
    email: PLACEHOLDER.member1@umd.edu
    contributions: >-
      PLACEHOLDER: what member 1 wrote, debugged, tested or documented.
      Write two to four sentences.
  - name: PLACEHOLDER Member 2 full name
    email: PLACEHOLDER.member2@umd.edu
    contributions: >-
      PLACEHOLDER: what member 2 wrote, debugged, tested or documented.
      Write two to four sentences.
  - name: PLACEHOLDER Member 3 full name
    email: PLACEHOLDER.member3@umd.edu
    contributions: >-
      PLACEHOLDER: what member 3 wrote, debugged, tested or documented.
      Write two to four sentences.
